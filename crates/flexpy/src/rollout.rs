//! `rollout`: the batch engine from Python.
//!
//! Inputs are copied into Rust vectors (small: `x0` is `(N, nx)`), outputs are allocated in
//! Rust and handed to numpy without a copy (`PyArray::from_vec`). The batch runs with the
//! interpreter released; the calling thread wakes every 20 ms to let Python check for signals
//! (Ctrl-C cancels the batch within one integration step of each running rollout, and raises
//! `KeyboardInterrupt`) and to report progress. The recorded arrays are allocated fallibly: a
//! refused allocation is a `MemoryError` naming the sizes, never an abort.

use crate::controller::Controller;
use crate::convert::{count_arg, flat_f64, real_arg, shape_str};
use crate::dispatch;
use crate::errors::{guard, internal_error, panic_message, param_err};
use crate::errors::{type_error, value_error};
use crate::model::{AnyModel, Model};
use crate::records::record_array;
use flexcore::integrate::{DopriOptions, IntegratorKind};
use flexcore::rollout::{
    cached_record_bytes, record_buffer, release_cached_records, run_batch_recording, thread_pool,
    BatchOutput, Lockstep, OutputSet, RolloutConfig, RolloutStatus,
};
use flexcore::Mechanism;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Arc;
use std::time::Duration;

struct Outputs {
    x: Vec<f64>,
    u: Vec<f64>,
    x_final: Vec<f64>,
    status: Vec<RolloutStatus>,
    y: Vec<f64>,
}

#[allow(clippy::too_many_arguments)]
fn to_dict<'py>(
    py: Python<'py>,
    out: Outputs,
    recorded: &OutputSet,
    n: usize,
    t: usize,
    nx: usize,
    nu: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", record_array(py, out.x, [n, t, nx])?)?;
    d.set_item("u", record_array(py, out.u, [n, t, nu])?)?;
    d.set_item("y", record_array(py, out.y, [n, t, recorded.ny()])?)?;
    d.set_item("output_names", recorded.labels().to_vec())?;
    d.set_item(
        "x_final",
        PyArray1::from_vec(py, out.x_final).reshape([n, nx])?,
    )?;
    let codes: Vec<u8> = out.status.iter().map(|s| s.code as u8).collect();
    let steps: Vec<i64> = out
        .status
        .iter()
        .map(|s| if s.code as u8 == 0 { -1 } else { s.step as i64 })
        .collect();
    d.set_item("status", PyArray1::from_vec(py, codes))?;
    d.set_item("fail_step", PyArray1::from_vec(py, steps))?;
    Ok(d)
}

pub(crate) fn config(
    dt: f64,
    steps: usize,
    control_every: usize,
    record_every: usize,
    integrator: &str,
    rtol: f64,
    atol: f64,
    state_bound: f64,
) -> PyResult<RolloutConfig> {
    let kind = IntegratorKind::from_name(integrator, DopriOptions { rtol, atol, max_steps: 100_000 }).ok_or_else(|| {
        value_error(format!(
            "integrator = '{integrator}' is unknown: expected 'euler', 'semi_implicit_euler', 'rk4', 'dopri5' or 'rosenbrock'"
        ))
    })?;
    let cfg = RolloutConfig {
        dt,
        steps,
        control_every,
        record_every,
        integrator: kind,
        state_bound,
        first_rollout: 0,
        study_rollouts: None,
    };
    cfg.validate().map_err(param_err)?;
    Ok(cfg)
}

/// Runs `work` with the interpreter released while polling for signals and progress.
/// Below this many state updates (`N * steps * nx`, a few milliseconds of work) the batch runs
/// on the calling thread: a watcher thread would cost more than the batch, and there is no
/// time for a Ctrl-C to matter.
const INLINE_WORK: usize = 200_000;

fn run_released<R: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
    total: usize,
    work_size: usize,
    progress_cb: Option<&Py<PyAny>>,
    work: impl FnOnce() -> R + Send,
) -> PyResult<R> {
    if work_size <= INLINE_WORK && progress_cb.is_none() {
        return guard(|| Ok(py.detach(work)));
    }
    let (joined, interrupted) = py.detach(|| {
        std::thread::scope(|scope| {
            let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
            let handle = scope.spawn(move || {
                let r = work();
                // The receiver may be gone only if the caller stopped waiting; nothing to do.
                let _ = done_tx.send(());
                r
            });
            let mut interrupted: Option<PyErr> = None;
            let mut last_reported = usize::MAX;
            let mut tick = 0usize;
            // Wake on completion at once (a panic drops the sender: also a wake-up), else every
            // 10 ms to let Python handle signals (a Ctrl-C waits at most that long) and every
            // other wake-up (20 ms) to report progress.
            while let Err(RecvTimeoutError::Timeout) =
                done_rx.recv_timeout(Duration::from_millis(10))
            {
                if interrupted.is_some() {
                    continue;
                }
                tick += 1;
                let done = progress.load(Ordering::Relaxed);
                let report = tick.is_multiple_of(2) && done != last_reported;
                let r = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = progress_cb.filter(|_| report) {
                        cb.call1(py, (done, total))?;
                    }
                    Ok(())
                });
                if report {
                    last_reported = done;
                }
                if let Err(e) = r {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
            (handle.join(), interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    match joined {
        Ok(r) => {
            if let Some(cb) = progress_cb {
                cb.call1(py, (progress.load(Ordering::Relaxed), total))?;
            }
            Ok(r)
        }
        Err(payload) => Err(internal_error(format!(
            "internal error (Rust panic in a rollout): {}",
            panic_message(&*payload)
        ))),
    }
}

/// Collects the per-rollout models of one concrete type.
macro_rules! typed_models {
    ($models:expr, $variant:ident) => {
        $models
            .iter()
            .map(|m| {
                #[allow(unreachable_patterns)]
                match &**m {
                    AnyModel::$variant(inner) => Ok(inner.clone()),
                    other => Err(type_error(format!(
                        "models: every model of a batch must be of one kind; got {} and {}",
                        $models[0].kind(),
                        other.kind()
                    ))),
                }
            })
            .collect::<PyResult<Vec<_>>>()
    };
}

/// A record buffer of `len` values ([`record_buffer`]: from the record cache, or fresh and
/// zeroed, with huge pages where `FLEXARM_HUGEPAGES=1`) that the batch writes whole, or
/// `MemoryError` naming `what` and the size when the allocation is refused (an address-space or
/// cgroup limit): `vec![0.0; len]` would abort the process instead. Fresh pages come from the
/// kernel lazily, so a large record costs nothing until written.
fn record_memory(len: usize, what: &str) -> PyResult<Vec<f64>> {
    record_buffer(len).ok_or_else(|| {
        PyMemoryError::new_err(format!(
            "{what} needs {:.2} GiB ({} bytes) and the allocation was refused: record fewer \
             samples (record_every=k), use record_every=0 for final states only, or split the batch",
            len as f64 * 8.0 / 2f64.powi(30),
            len as u128 * 8
        ))
    })
}

/// Refuses a batch whose recorded arrays (`N * T * (nx + nu + ny)` float64) exceed
/// `memory_limit` bytes (what the caller found available), before anything is allocated.
/// The record cache's memory counts as available (the batch takes it, or it is freed first).
fn check_memory(n: usize, t: usize, width: usize, memory_limit: Option<usize>) -> PyResult<()> {
    let needed = n
        .checked_mul(t)
        .and_then(|v| v.checked_mul(width))
        .and_then(|v| v.checked_mul(8));
    let memory_limit = memory_limit.map(|limit| {
        let cached = cached_record_bytes();
        if cached > 0 && needed.is_none_or(|b| b > limit) {
            // Not enough without the cache: give it back so the batch can have it.
            release_cached_records();
        }
        limit.saturating_add(cached)
    });
    let Some(limit) = memory_limit else {
        return match needed {
            Some(_) => Ok(()),
            None => Err(PyMemoryError::new_err(format!(
                "the recorded trajectories ({n} rollouts x {t} records x {width} values) need \
                 more than the address space: record fewer samples (record_every=k), use \
                 record_every=0 for final states only, or split the batch"
            ))),
        };
    };
    let size = match needed {
        Some(b) if b <= limit => return Ok(()),
        Some(b) => format!("{:.2} GiB ({b} bytes)", b as f64 / 2f64.powi(30)),
        None => "more than the address space".to_string(),
    };
    Err(PyMemoryError::new_err(format!(
        "the recorded trajectories ({n} rollouts x {t} records x {width} values) need {size} \
         but only {:.2} GiB ({limit} bytes) is available (the smallest of free memory, the \
         process's address-space and data limits and the cgroup limit): record fewer samples \
         (record_every=k), use record_every=0 for final states only, or split the batch",
        limit as f64 / 2f64.powi(30)
    )))
}

/// The shape `(n, t, w)` of a record, for messages.
fn dims(n: usize, t: usize, w: usize) -> String {
    format!("({n}, {t}, {w})")
}

/// One batch as `rollout` read and checked it, for either path (a native controller stepped
/// per rollout in parallel, or a Python callable stepped in lockstep): the models of one
/// kind, `x0 (n, nx)`, the settings, the recorded outputs and the record sizes.
struct Batch<'a, M> {
    models: &'a [M],
    x0: &'a [f64],
    cfg: &'a RolloutConfig,
    recorded: OutputSet,
    /// Rollouts, states, inputs, records per rollout.
    n: usize,
    nx: usize,
    nu: usize,
    t: usize,
    threads: Option<usize>,
    progress: Option<&'a Py<PyAny>>,
    memory_limit: Option<usize>,
}

impl<'a, M: Mechanism> Batch<'a, M> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        models: &'a [M],
        x0: &'a [f64],
        cfg: &'a RolloutConfig,
        names: &[String],
        nu: usize,
        threads: Option<usize>,
        progress: Option<&'a Py<PyAny>>,
        memory_limit: Option<usize>,
    ) -> PyResult<Self> {
        let recorded = OutputSet::new(names, models).map_err(param_err)?;
        let nx = models[0].nx();
        Ok(Self {
            models,
            x0,
            cfg,
            recorded,
            n: x0.len() / nx.max(1),
            nx,
            nu,
            t: cfg.n_records(),
            threads,
            progress,
            memory_limit,
        })
    }

    /// The state updates of `steps` steps of every rollout (`N * steps * nx`): what decides
    /// whether a stretch of work runs inline or with the signal watcher of [`run_released`].
    fn work_size(&self, steps: usize) -> usize {
        self.n.saturating_mul(steps).saturating_mul(self.nx)
    }

    /// The state and input records `x (n, t, nx)`, `u (n, t, nu)`, after checking that
    /// all the records (`ny` outputs too) fit `memory_limit`: the one allocation path of both.
    fn state_input_records(&self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let (n, t, nx, nu) = (self.n, self.t, self.nx, self.nu);
        check_memory(n, t, nx + nu + self.recorded.ny(), self.memory_limit)?;
        Ok((
            record_memory(
                n * t * nx,
                &format!("the recorded states x {}", dims(n, t, nx)),
            )?,
            record_memory(
                n * t * nu,
                &format!("the recorded inputs u {}", dims(n, t, nu)),
            )?,
        ))
    }
}

fn run_native<M: Mechanism>(
    py: Python<'_>,
    batch: &Batch<'_, M>,
    controller: &Controller,
) -> PyResult<Outputs> {
    let Batch {
        models,
        x0,
        cfg,
        ref recorded,
        n,
        nx,
        t,
        ..
    } = *batch;
    let ny = recorded.ny();
    let (x, u) = batch.state_input_records()?;
    let mut out = Outputs {
        x,
        u,
        x_final: record_memory(n * nx, "the final states")?,
        status: vec![RolloutStatus::OK; n],
        y: record_memory(
            n * t * ny,
            &format!("the recorded outputs y {}", dims(n, t, ny)),
        )?,
    };
    let cancel = AtomicBool::new(false);
    let progress = AtomicUsize::new(0);
    let ctrl = controller.inner.clone();
    let work_size = batch.work_size(cfg.steps);
    let released = run_released(py, &cancel, &progress, n, work_size, batch.progress, || {
        run_batch_recording(
            models,
            &*ctrl,
            x0,
            cfg,
            BatchOutput {
                x: &mut out.x,
                u: &mut out.u,
                x_final: &mut out.x_final,
                status: &mut out.status,
            },
            (recorded, &mut out.y),
            batch.threads,
            &cancel,
            &progress,
        )
    });
    let result = match released {
        Ok(r) => r,
        Err(e) => {
            free_in_background(out);
            return Err(e);
        }
    };
    result.map_err(param_err)?;
    Ok(out)
}

/// Drops `buffers` on a short-lived thread, so that an interrupted batch raises at once
/// instead of after the kernel has unmapped every touched page of its records (tens of
/// milliseconds for the 820 MB case of `benchmarks/interrupt_latency.py`). If no thread can
/// be started, they are dropped here.
fn free_in_background<T: Send + 'static>(buffers: T) {
    let _ = std::thread::Builder::new()
        .name("flexarm-free".into())
        .spawn(move || drop(buffers));
}

/// A callable's name for messages: its `__qualname__` (or its repr).
fn callable_name(callback: &Bound<'_, PyAny>) -> String {
    callback
        .getattr("__qualname__")
        .and_then(|q| q.extract::<String>())
        .or_else(|_| callback.repr().map(|r| r.to_string()))
        .unwrap_or_else(|_| "?".to_string())
}

/// The callback's output at time `t` as `(N, nu)` row-major inputs. Accepted: exactly
/// `(N, nu)`; `(nu,)`, the same inputs for every rollout (broadcast); and, for `nu = 1`, `(N,)`.
/// Anything else (a transposed `(nu, N)` array, `None`, complex or non-numeric values) is an
/// error naming the callback.
fn callback_inputs(
    u_obj: &Bound<'_, PyAny>,
    callback: &Bound<'_, PyAny>,
    n: usize,
    nu: usize,
    t: f64,
) -> PyResult<Vec<f64>> {
    let name = || format!("the controller callable {}", callable_name(callback));
    let what = || format!("{} at t = {t}: its output", name());
    // Torques are numbers: strings that happen to parse are refused too.
    let kind: Option<String> = u_obj
        .py()
        .import("numpy")?
        .call_method1("asarray", (u_obj,))
        .and_then(|a| a.getattr("dtype")?.getattr("kind")?.extract())
        .ok();
    if let Some(k) = kind.filter(|k| !matches!(k.as_str(), "f" | "i" | "u" | "b" | "c" | "O")) {
        return Err(type_error(format!(
            "{} must be an array of real numbers, got dtype kind '{k}'",
            what()
        )));
    }
    let (u, shape) = flat_f64(u_obj, &what())?;
    if shape == [n, nu] || (nu == 1 && shape == [n]) {
        return Ok(u);
    }
    if shape == [nu] {
        return Ok(u.iter().copied().cycle().take(n * nu).collect());
    }
    Err(value_error(format!(
        "{} returned shape {shape:?}; expected ({n}, {nu}) at t = {t} (or ({nu},), the same \
         inputs for every rollout)",
        name()
    )))
}

/// Runs `work` on `pool` (the `threads` asked for), or on rayon's global pool.
fn on_pool<R: Send>(pool: Option<&rayon::ThreadPool>, work: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(work),
        None => work(),
    }
}

fn run_lockstep<M: Mechanism>(
    py: Python<'_>,
    batch: &Batch<'_, M>,
    callback: &Bound<'_, PyAny>,
) -> PyResult<Outputs> {
    let (cfg, nx, nu, recorded) = (batch.cfg, batch.nx, batch.nu, &batch.recorded);
    let records = batch.state_input_records()?;
    let mut lock =
        Lockstep::with_records(batch.models, nu, batch.x0, *cfg, records).map_err(param_err)?;
    let n = lock.n_rollouts();
    let pool = match batch.threads {
        Some(t) => Some(thread_pool(t).map_err(param_err)?),
        None => None,
    };
    let mut states = vec![0.0; n * nx];
    let total = cfg.n_control_steps();
    let cancel = AtomicBool::new(false);
    let no_progress = AtomicUsize::new(0);
    while let Some((k, t)) = lock.next_control() {
        if let Err(e) = py.check_signals() {
            lock.cancel();
            return Err(e);
        }
        lock.states_into(&mut states);
        let xs = PyArray1::from_slice(py, &states).reshape([n, nx])?;
        let u_obj = callback.call1((t, xs)).inspect_err(|_| lock.cancel())?;
        let u = callback_inputs(&u_obj, callback, n, nu, t).inspect_err(|_| lock.cancel())?;
        // A long control period runs with the watcher of `run_released`, so Ctrl-C stops it
        // within a step instead of at the next period.
        let work_size = batch.work_size(cfg.control_every.min(cfg.steps));
        let lock_ref = &mut lock;
        let advanced = run_released(py, &cancel, &no_progress, 0, work_size, None, || {
            on_pool(pool.as_deref(), || {
                lock_ref.advance_cancellable(&u, &cancel)
            })
        });
        if let Err(e) = advanced {
            lock.cancel();
            return Err(e);
        }
        if let Some(cb) = batch.progress {
            if k % 10 == 0 {
                cb.call1(py, (k + 1, total))?;
            }
        }
    }
    let ((x, u, x_final, status), y) =
        py.detach(|| on_pool(pool.as_deref(), || lock.finish_recording(recorded)));
    Ok(Outputs {
        x,
        u,
        x_final,
        status,
        y,
    })
}

/// Parses and checks the rollout settings (the one place they are validated; Python's
/// `flexarm.rollout` calls [`rollout_settings`] and passes the result on).
#[allow(clippy::too_many_arguments)]
fn parse_settings(
    dt: &Bound<'_, PyAny>,
    steps: &Bound<'_, PyAny>,
    control_every: &Bound<'_, PyAny>,
    record_every: &Bound<'_, PyAny>,
    integrator: &Bound<'_, PyAny>,
    rtol: &Bound<'_, PyAny>,
    atol: &Bound<'_, PyAny>,
    state_bound: &Bound<'_, PyAny>,
    threads: &Bound<'_, PyAny>,
) -> PyResult<(RolloutConfig, String, f64, f64, Option<usize>)> {
    let dt = real_arg(dt, "dt")?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(value_error(format!(
            "dt = {} is invalid: expected a finite number > 0 (s)",
            py_float(dt)
        )));
    }
    let steps = count_arg(steps, "steps", 1)?;
    let control_every = count_arg(control_every, "control_every", 1)?;
    let record_every = count_arg(record_every, "record_every", 0)?;
    let integrator: String = integrator.extract().map_err(|_| {
        type_error(format!(
            "integrator must be a string, got {}",
            integrator
                .get_type()
                .name()
                .map_or_else(|_| "?".to_string(), |n| n.to_string())
        ))
    })?;
    let (rtol, atol) = (real_arg(rtol, "rtol")?, real_arg(atol, "atol")?);
    for (name, v) in [("rtol", rtol), ("atol", atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(value_error(format!(
                "{name} = {} is invalid: expected a finite number > 0",
                py_float(v)
            )));
        }
    }
    let state_bound = real_arg(state_bound, "state_bound")?;
    if state_bound.is_nan() || state_bound <= 0.0 {
        return Err(value_error(format!(
            "state_bound = {} is invalid: expected a number > 0",
            py_float(state_bound)
        )));
    }
    let threads = if threads.is_none() {
        None
    } else {
        Some(count_arg(threads, "threads", 1)?)
    };
    let cfg = config(
        dt,
        steps,
        control_every,
        record_every,
        &integrator,
        rtol,
        atol,
        state_bound,
    )?;
    Ok((cfg, integrator, rtol, atol, threads))
}

/// `v` as Python's `repr` shows it for the common cases (`0.0`, `-0.001`, `nan`, `inf`), so
/// messages read the same as the value the user typed.
fn py_float(v: f64) -> String {
    if v.is_nan() {
        "nan".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{v:?}")
    }
}

/// Checks rollout settings and returns them normalised: `(dt, steps, control_every,
/// record_every, integrator, rtol, atol, state_bound, threads)`. Errors name the argument and
/// the value (`steps = 10**30` is a `ValueError`, not an `OverflowError`).
#[pyfunction]
#[pyo3(signature = (*, dt, steps, control_every, record_every, integrator, rtol, atol, state_bound, threads))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn rollout_settings(
    dt: &Bound<'_, PyAny>,
    steps: &Bound<'_, PyAny>,
    control_every: &Bound<'_, PyAny>,
    record_every: &Bound<'_, PyAny>,
    integrator: &Bound<'_, PyAny>,
    rtol: &Bound<'_, PyAny>,
    atol: &Bound<'_, PyAny>,
    state_bound: &Bound<'_, PyAny>,
    threads: &Bound<'_, PyAny>,
) -> PyResult<(
    f64,
    usize,
    usize,
    usize,
    String,
    f64,
    f64,
    f64,
    Option<usize>,
)> {
    let (cfg, integrator, rtol, atol, threads) = parse_settings(
        dt,
        steps,
        control_every,
        record_every,
        integrator,
        rtol,
        atol,
        state_bound,
        threads,
    )?;
    Ok((
        cfg.dt,
        cfg.steps,
        cfg.control_every,
        cfg.record_every,
        integrator,
        rtol,
        atol,
        cfg.state_bound,
        threads,
    ))
}

/// Runs a batch. `controller` is a native `Controller` or a callable `(t, x (N, nx)) -> (N, nu)`.
/// Returns a dict with `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`, `status (N,) uint8`,
/// `fail_step (N,) int64` (-1 for ok), `y (N, T, ny)` (the recorded `outputs`) and
/// `output_names` (`ny` labels).
#[pyfunction]
#[pyo3(signature = (models, controller, x0, *, dt, steps, control_every=1, record_every=1, integrator="rk4", rtol=1e-8, atol=1e-10, state_bound=1e6, threads=None, progress=None, outputs=Vec::new(), memory_limit=None, first_rollout=None, study_rollouts=None))]
#[allow(clippy::too_many_arguments)]
pub fn rollout<'py>(
    py: Python<'py>,
    models: Vec<PyRef<'py, Model>>,
    controller: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    dt: f64,
    steps: usize,
    control_every: usize,
    record_every: usize,
    integrator: &str,
    rtol: f64,
    atol: f64,
    state_bound: f64,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
    outputs: Vec<String>,
    memory_limit: Option<usize>,
    first_rollout: Option<&Bound<'py, PyAny>>,
    study_rollouts: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    if models.is_empty() {
        return Err(value_error("models: at least one model is needed"));
    }
    if threads == Some(0) {
        return Err(value_error(
            "threads = 0 is invalid: expected an integer >= 1 or None",
        ));
    }
    let cfg = config(
        dt,
        steps,
        control_every,
        record_every,
        integrator,
        rtol,
        atol,
        state_bound,
    )?;
    let cfg = RolloutConfig {
        first_rollout: match first_rollout {
            Some(v) => count_arg(v, "first_rollout", 0)?,
            None => 0,
        },
        study_rollouts: match study_rollouts {
            Some(v) if !v.is_none() => Some(count_arg(v, "study_rollouts", 1)?),
            _ => None,
        },
        ..cfg
    };
    let models: Vec<Arc<AnyModel>> = models.iter().map(|m| m.inner.clone()).collect();
    let nx = models[0].nx();
    let (x0, shape) = flat_f64(x0, "x0")?;
    // `(nx,)` is one rollout.
    let n = match shape.as_slice() {
        [m] if *m == nx => 1,
        [n, m] if *m == nx && *n > 0 => *n,
        _ => {
            return Err(value_error(format!(
                "x0 must have shape ({nx},) or (N >= 1, {nx}), got {}",
                shape_str(&shape)
            )))
        }
    };
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!(
            "x0[{}, {}] = {} is not finite",
            i / nx,
            i % nx,
            py_float(x0[i])
        )));
    }
    let native: Option<PyRef<'py, Controller>> = controller.extract().ok();
    let nu = match &native {
        Some(c) => c.inner.nu(),
        None => models[0].nu(),
    };
    if let Some(c) = &native {
        if c.inner.nu() != models[0].nu() {
            return Err(value_error(format!(
                "controller {} produces nu = {} inputs but the model has nu = {}",
                c.name,
                c.inner.nu(),
                models[0].nu()
            )));
        }
    } else if !controller.is_callable() {
        return Err(type_error(
            "controller must be a flexarm controller or a callable (t, x) -> u",
        ));
    }
    let t = cfg.n_records();
    let prog = progress.as_ref();
    macro_rules! run_typed {
        ($variant:ident) => {{
            let ms = typed_models!(models, $variant)?;
            let batch = Batch::new(&ms, &x0, &cfg, &outputs, nu, threads, prog, memory_limit)?;
            let out = match &native {
                Some(c) => run_native(py, &batch, c)?,
                None => run_lockstep(py, &batch, controller)?,
            };
            Ok((out, batch.recorded))
        }};
    }
    let (out, recorded) = guard(|| match &*models[0] {
        AnyModel::TwoLink(_) => run_typed!(TwoLink),
        AnyModel::FlexibleLink(_) => run_typed!(FlexibleLink),
        AnyModel::PlanarChain(_) => run_typed!(PlanarChain),
        AnyModel::FlexibleJointArm(_) => run_typed!(FlexibleJointArm),
    })?;
    to_dict(py, out, &recorded, n, t, nx, nu)
}

/// Splits an output name into `(base, component)`: `"joint:0"` -> `("joint", 0)`,
/// `"point:0.5"` -> `("point:0.5", None)` (the one parser of output names, see `rollout`'s
/// `outputs`).
#[pyfunction]
pub fn split_output(name: &Bound<'_, PyAny>) -> PyResult<(String, Option<usize>)> {
    let name: String = name.extract().map_err(|_| {
        type_error(format!(
            "output name must be a string, got {}",
            name.get_type()
                .name()
                .map_or_else(|_| "?".to_string(), |n| n.to_string())
        ))
    })?;
    let (base, index) = flexcore::rollout::split_output("output", &name).map_err(param_err)?;
    Ok((base.to_string(), index))
}

/// Labels of the columns `rollout(model, ..., outputs=names)` records, `ny` of them
/// (`tip_x`, `tip_y`, `tip_angle[0]`, `kinetic_energy`, ...); checks the names against `model`.
#[pyfunction]
pub fn output_labels(model: PyRef<'_, Model>, names: Vec<String>) -> PyResult<Vec<String>> {
    let set = dispatch!(&*model.inner, m => OutputSet::new(&names, std::slice::from_ref(m)))
        .map_err(param_err)?;
    Ok(set.labels().to_vec())
}

/// Bytes the recorded arrays of a batch would take (for up-front memory checks); `ny`
/// recorded outputs per record.
#[pyfunction]
#[pyo3(signature = (n, steps, record_every, nx, nu, ny=0))]
pub fn recorded_bytes(
    n: usize,
    steps: usize,
    record_every: usize,
    nx: usize,
    nu: usize,
    ny: usize,
) -> Option<usize> {
    let t = steps.checked_div(record_every).map_or(0, |v| v + 1);
    n.checked_mul(t)?.checked_mul(nx + nu + ny)?.checked_mul(8)
}
