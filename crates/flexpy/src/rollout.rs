//! `rollout`: the batch engine from Python.
//!
//! Inputs are copied into Rust vectors (small: `x0` is `(N, nx)`), outputs are allocated in
//! Rust and handed to numpy without a copy (`PyArray::from_vec`). The batch runs with the
//! interpreter released; the calling thread wakes every 20 ms to let Python check for signals
//! (Ctrl-C cancels the batch within one control period of each running rollout, and raises
//! `KeyboardInterrupt`) and to report progress.

use crate::controller::Controller;
use crate::convert::flat_f64;
use crate::dispatch;
use crate::errors::{guard, internal_error, panic_message, param_err};
use crate::errors::{type_error, value_error};
use crate::model::{AnyModel, Model};
use flexcore::integrate::{DopriOptions, IntegratorKind};
use flexcore::rollout::{
    run_batch_recording, thread_pool, BatchOutput, Lockstep, OutputSet, RolloutConfig,
    RolloutStatus,
};
use flexcore::Mechanism;
use numpy::{PyArray1, PyArrayMethods};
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
    d.set_item("x", PyArray1::from_vec(py, out.x).reshape([n, t, nx])?)?;
    d.set_item("u", PyArray1::from_vec(py, out.u).reshape([n, t, nu])?)?;
    d.set_item(
        "y",
        PyArray1::from_vec(py, out.y).reshape([n, t, recorded.ny()])?,
    )?;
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
            "integrator = {integrator:?} is unknown: expected 'euler', 'semi_implicit_euler', 'rk4', 'dopri5' or 'rosenbrock'"
        ))
    })?;
    let cfg = RolloutConfig {
        dt,
        steps,
        control_every,
        record_every,
        integrator: kind,
        state_bound,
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
            // Wake on completion at once (a panic drops the sender: also a wake-up), else every
            // 20 ms to let Python handle signals and report progress.
            while let Err(RecvTimeoutError::Timeout) =
                done_rx.recv_timeout(Duration::from_millis(20))
            {
                if interrupted.is_some() {
                    continue;
                }
                let done = progress.load(Ordering::Relaxed);
                let r = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = progress_cb {
                        if done != last_reported {
                            cb.call1(py, (done, total))?;
                        }
                    }
                    Ok(())
                });
                last_reported = done;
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

#[allow(clippy::too_many_arguments)]
fn run_native<M: Mechanism>(
    py: Python<'_>,
    models: &[M],
    controller: &Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
    names: &[String],
    threads: Option<usize>,
    progress_cb: Option<&Py<PyAny>>,
) -> PyResult<(Outputs, OutputSet)> {
    let recorded = OutputSet::new(names, models).map_err(param_err)?;
    let nx = models[0].nx();
    let nu = controller.inner.nu();
    let ny = recorded.ny();
    let n = x0.len() / nx.max(1);
    let t = cfg.n_records();
    let size = n.checked_mul(t).and_then(|v| v.checked_mul(nx + nu + ny));
    if size.is_none() {
        return Err(value_error("the requested batch is too large to address"));
    }
    let mut out = Outputs {
        x: vec![0.0; n * t * nx],
        u: vec![0.0; n * t * nu],
        x_final: vec![0.0; n * nx],
        status: vec![RolloutStatus::OK; n],
        y: vec![0.0; n * t * ny],
    };
    let cancel = AtomicBool::new(false);
    let progress = AtomicUsize::new(0);
    let ctrl = controller.inner.clone();
    let work_size = n.saturating_mul(cfg.steps).saturating_mul(nx);
    let result = run_released(py, &cancel, &progress, n, work_size, progress_cb, || {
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
            (&recorded, &mut out.y),
            threads,
            &cancel,
            &progress,
        )
    })?;
    result.map_err(param_err)?;
    Ok((out, recorded))
}

#[allow(clippy::too_many_arguments)]
fn run_lockstep<M: Mechanism>(
    py: Python<'_>,
    models: &[M],
    callback: &Bound<'_, PyAny>,
    nu: usize,
    x0: &[f64],
    cfg: &RolloutConfig,
    names: &[String],
    threads: Option<usize>,
    progress_cb: Option<&Py<PyAny>>,
) -> PyResult<(Outputs, OutputSet)> {
    let recorded = OutputSet::new(names, models).map_err(param_err)?;
    let nx = models[0].nx();
    let mut lock = Lockstep::new(models, nu, x0, *cfg).map_err(param_err)?;
    let n = lock.n_rollouts();
    let pool = match threads {
        Some(t) => Some(thread_pool(t).map_err(param_err)?),
        None => None,
    };
    let mut states = vec![0.0; n * nx];
    let total = cfg.n_control_steps();
    while let Some((k, t)) = lock.next_control() {
        if let Err(e) = py.check_signals() {
            lock.cancel();
            return Err(e);
        }
        lock.states_into(&mut states);
        let xs = PyArray1::from_slice(py, &states).reshape([n, nx])?;
        let u_obj = callback.call1((t, xs)).inspect_err(|_| lock.cancel())?;
        let (u, shape) = flat_f64(&u_obj, "controller output")?;
        if u.len() != n * nu || (shape.len() != 2 && !(shape.len() == 1 && nu == 1)) {
            lock.cancel();
            return Err(value_error(format!(
                "the controller callable returned shape {shape:?}; expected ({n}, {nu}) at t = {t}"
            )));
        }
        py.detach(|| match &pool {
            Some(p) => p.install(|| lock.advance(&u)),
            None => lock.advance(&u),
        });
        if let Some(cb) = progress_cb {
            if k % 10 == 0 {
                cb.call1(py, (k + 1, total))?;
            }
        }
    }
    let ((x, u, x_final, status), y) = py.detach(|| match &pool {
        Some(p) => p.install(|| lock.finish_recording(&recorded)),
        None => lock.finish_recording(&recorded),
    });
    Ok((
        Outputs {
            x,
            u,
            x_final,
            status,
            y,
        },
        recorded,
    ))
}

/// Runs a batch. `controller` is a native `Controller` or a callable `(t, x (N, nx)) -> (N, nu)`.
/// Returns a dict with `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`, `status (N,) uint8`,
/// `fail_step (N,) int64` (-1 for ok), `y (N, T, ny)` (the recorded `outputs`) and
/// `output_names` (`ny` labels).
#[pyfunction]
#[pyo3(signature = (models, controller, x0, *, dt, steps, control_every=1, record_every=1, integrator="rk4", rtol=1e-8, atol=1e-10, state_bound=1e6, threads=None, progress=None, outputs=Vec::new()))]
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
    let models: Vec<Arc<AnyModel>> = models.iter().map(|m| m.inner.clone()).collect();
    let nx = 2 * models[0].nq();
    let (x0, shape) = flat_f64(x0, "x0")?;
    if shape.len() != 2 || shape[1] != nx || shape[0] == 0 {
        return Err(value_error(format!(
            "x0 must have shape (N >= 1, nx = {nx}), got {shape:?}"
        )));
    }
    let n = shape[0];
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
            match &native {
                Some(c) => run_native(py, &ms, c, &x0, &cfg, &outputs, threads, prog),
                None => run_lockstep(py, &ms, controller, nu, &x0, &cfg, &outputs, threads, prog),
            }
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
