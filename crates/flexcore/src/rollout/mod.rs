//! The batch rollout engine.
//!
//! A batch is `N` independent rollouts of one model type (one shared model, or one model per
//! rollout for Monte Carlo parameter studies) under one controller. Rollouts run in parallel
//! with rayon; each worker owns its model workspace, integrator buffers and controller
//! instance, made once, so the step loop allocates nothing. A rollout's result depends only on
//! its own inputs (its row of `x0`, its model, its index), never on the thread that ran it or
//! on what that thread ran before: results are bit-identical for any thread count and chunking.
//!
//! Timing: the state is advanced in sample intervals of `dt`; the controller is evaluated every
//! `control_every` intervals and its output held (zero-order hold); every `record_every`
//! intervals `(x, u)` is recorded, so record `j` is at `t = j * record_every * dt` and record 0
//! is `x0`. `u` at a record is the input applied from that time on (at the final record, the
//! input held over the last interval). `record_every = 0` records
//! nothing (summary mode: final state and status only, constant memory per rollout).
//!
//! A rollout that fails (non-finite state or input, a state component beyond `state_bound`,
//! a model error such as a mass matrix that lost definiteness, an adaptive-step failure) stops,
//! is flagged with the step at which the bad state appeared, and its remaining records are NaN;
//! its `x_final` is the last good state. The other rollouts carry on.

use crate::control::{Controller, ControllerInstance};
use crate::error::ModelError;
use crate::error::ParamError;
use crate::integrate::{Integrator, IntegratorKind, OdeRhs, StepError};
use crate::linalg::{cholesky_in_place, cholesky_solve};
use crate::model::two_link::TwoLinkArm;
use crate::model::Mechanism;
use nalgebra::DMatrix;
use num_dual::Dual64;
use rayon::prelude::*;

mod lanes;
mod lockstep;
pub use lockstep::Lockstep;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Timing and integration settings of a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutConfig {
    /// Sample interval (s).
    pub dt: f64,
    /// Number of sample intervals; the rollout ends at `t = steps * dt`.
    pub steps: usize,
    /// Control period in sample intervals (>= 1).
    pub control_every: usize,
    /// Recording stride in sample intervals; 0 records nothing.
    pub record_every: usize,
    pub integrator: IntegratorKind,
    /// A rollout whose state has a component with `|x_i| > state_bound` is flagged diverged.
    pub state_bound: f64,
}

impl RolloutConfig {
    pub fn new(dt: f64, steps: usize, integrator: IntegratorKind) -> Self {
        Self {
            dt,
            steps,
            control_every: 1,
            record_every: 1,
            integrator,
            state_bound: 1e6,
        }
    }

    /// Number of records per rollout, `T`.
    pub fn n_records(&self) -> usize {
        self.steps
            .checked_div(self.record_every)
            .map_or(0, |n| n + 1)
    }

    /// Number of control periods that start inside the rollout.
    pub fn n_control_steps(&self) -> usize {
        self.steps.div_ceil(self.control_every.max(1))
    }

    /// Time of record `j` (s).
    pub fn record_time(&self, j: usize) -> f64 {
        (j * self.record_every) as f64 * self.dt
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(ParamError::new("dt", self.dt, "a finite number > 0 (s)"));
        }
        if self.steps == 0 {
            return Err(ParamError::new("steps", 0, "an integer >= 1"));
        }
        if self.control_every == 0 {
            return Err(ParamError::new("control_every", 0, "an integer >= 1"));
        }
        if self.state_bound.is_nan() || self.state_bound <= 0.0 {
            return Err(ParamError::new(
                "state_bound",
                self.state_bound,
                "a number > 0",
            ));
        }
        if let IntegratorKind::DormandPrince(o) = self.integrator {
            if !(o.rtol > 0.0 && o.rtol.is_finite()) {
                return Err(ParamError::new("rtol", o.rtol, "a finite number > 0"));
            }
            if !(o.atol > 0.0 && o.atol.is_finite()) {
                return Err(ParamError::new("atol", o.atol, "a finite number > 0"));
            }
        }
        Ok(())
    }
}

/// How a rollout ended. The numeric codes are what the Python layer sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StatusCode {
    Ok = 0,
    /// A state or input became NaN or infinite.
    NonFinite = 1,
    /// A state component exceeded `state_bound`.
    Diverged = 2,
    /// The model could not be evaluated (mass matrix not positive definite).
    ModelError = 3,
    /// The adaptive integrator failed (step-size underflow, too many steps).
    StepFailure = 4,
    /// The batch was cancelled (Ctrl-C) before this rollout finished.
    Cancelled = 5,
}

impl StatusCode {
    pub fn name(self) -> &'static str {
        match self {
            StatusCode::Ok => "ok",
            StatusCode::NonFinite => "non_finite",
            StatusCode::Diverged => "diverged",
            StatusCode::ModelError => "model_error",
            StatusCode::StepFailure => "step_failure",
            StatusCode::Cancelled => "cancelled",
        }
    }
}

/// The end of a rollout: its status and, unless ok, the step at which it stopped
/// (the record time index is `step / record_every`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RolloutStatus {
    pub code: StatusCode,
    pub step: usize,
}

impl RolloutStatus {
    pub const OK: RolloutStatus = RolloutStatus {
        code: StatusCode::Ok,
        step: 0,
    };
}

/// Output buffers of one rollout, rows of the batch arrays.
pub struct RolloutSlot<'a> {
    /// `(T, nx)` records.
    pub x: &'a mut [f64],
    /// `(T, nu)` records.
    pub u: &'a mut [f64],
    /// `(nx,)` final (or last good) state.
    pub x_final: &'a mut [f64],
    pub status: &'a mut RolloutStatus,
}

/// The per-rollout stepping machinery, shared by the Rust-controller and the lockstep
/// (Python-callback) modes.
pub struct Stepper<'m, M: Mechanism> {
    model: &'m M,
    data: M::Data<f64>,
    integrator: Integrator,
    /// Dual-number workspace for Jacobians, made only for an implicit integrator.
    jacobian: Option<JacobianWork<M>>,
}

/// Buffers for the exact Jacobian `df/dx` of a model by forward-mode dual numbers.
struct JacobianWork<M: Mechanism> {
    data: M::Data<Dual64>,
    q: Vec<Dual64>,
    qd: Vec<Dual64>,
    /// `(nq, nq)` dual `M(q)`, `(nq, nu)` dual `B(q)`, `(nq,)` dual `h(q, qdot)`.
    mass: DMatrix<Dual64>,
    input: DMatrix<Dual64>,
    bias: Vec<Dual64>,
    /// `(nq, nq)` `M(q)` and its Cholesky factor in place.
    mass_f64: DMatrix<f64>,
    /// `(nq, nx)`: `d(B u - h - M qdd)/dx`, then `d qdd / dx`.
    rhs: DMatrix<f64>,
}

impl<M: Mechanism> JacobianWork<M> {
    fn new(model: &M) -> Self {
        let (nq, nu) = (model.nq(), model.nu());
        let zero = Dual64::from_re(0.0);
        Self {
            data: model.make_data(),
            q: vec![zero; nq],
            qd: vec![zero; nq],
            mass: DMatrix::from_element(nq, nq, zero),
            input: DMatrix::from_element(nq, nu, zero),
            bias: vec![zero; nq],
            mass_f64: DMatrix::zeros(nq, nq),
            rhs: DMatrix::zeros(nq, 2 * nq),
        }
    }
}

/// The ODE right-hand side of a model under a held input, with its Jacobian when a dual-number
/// workspace is given.
struct ModelRhs<'a, M: Mechanism> {
    model: &'a M,
    data: &'a mut M::Data<f64>,
    u: &'a [f64],
    jacobian: Option<&'a mut JacobianWork<M>>,
}

impl<M: Mechanism> OdeRhs for ModelRhs<'_, M> {
    #[inline(always)]
    fn eval(&mut self, x: &[f64], xdot: &mut [f64]) -> Result<(), ModelError> {
        self.model.state_derivative(self.data, x, self.u, xdot)
    }

    /// `f = [qdot, qdd]` with `M(q) qdd + h(q, qdot) = B(q) u`, so
    /// `df/dx = [[0, I], [M^-1 d(B u - h - M qdd)/dx]]` (`qdd` held at its value in `f`).
    /// One dual-number pass of `h` per column, plus `M` and `B` for the `q` columns; one
    /// `f64` Cholesky of `M` for all columns. Exact to rounding, like
    /// [`state_jacobians`](crate::linearize::state_jacobians), at about half its cost (no
    /// dual-number solve per column, no mass matrix for the velocity columns).
    fn jacobian(&mut self, x: &[f64], f: &[f64], jac: &mut [f64]) -> Result<bool, ModelError> {
        let Some(w) = self.jacobian.as_deref_mut() else {
            return Ok(false);
        };
        let model = self.model;
        let nq = model.nq();
        let nx = 2 * nq;
        let (q, qd) = x.split_at(nq);
        let qdd = &f[nq..];
        for i in 0..nq {
            w.q[i] = Dual64::from_re(q[i]);
            w.qd[i] = Dual64::from_re(qd[i]);
        }
        for j in 0..nx {
            if j < nq {
                w.q[j].eps = 1.0;
            } else {
                w.qd[j - nq].eps = 1.0;
            }
            model.bias(&mut w.data, &w.q, &w.qd, &mut w.bias);
            for i in 0..nq {
                w.rhs[(i, j)] = -w.bias[i].eps;
            }
            if j < nq {
                model.mass_matrix(&mut w.data, &w.q, &mut w.mass);
                model.input_matrix(&mut w.data, &w.q, &mut w.input);
                for i in 0..nq {
                    let mut s = 0.0;
                    for (k, &a) in qdd.iter().enumerate() {
                        s += w.mass[(i, k)].eps * a;
                    }
                    for (k, &uk) in self.u.iter().enumerate() {
                        s -= w.input[(i, k)].eps * uk;
                    }
                    w.rhs[(i, j)] -= s;
                }
                w.q[j].eps = 0.0;
            } else {
                w.qd[j - nq].eps = 0.0;
            }
        }
        model.mass_matrix(self.data, q, &mut w.mass_f64);
        cholesky_in_place(&mut w.mass_f64)
            .map_err(|_| ModelError::MassMatrixNotPositiveDefinite)?;
        for j in 0..nx {
            cholesky_solve(&w.mass_f64, &mut w.rhs.as_mut_slice()[j * nq..(j + 1) * nq]);
        }
        for i in 0..nq {
            let row = &mut jac[i * nx..(i + 1) * nx];
            row.fill(0.0);
            row[nq + i] = 1.0;
            for j in 0..nx {
                jac[(nq + i) * nx + j] = w.rhs[(i, j)];
            }
        }
        Ok(true)
    }
}

impl<'m, M: Mechanism> Stepper<'m, M> {
    pub fn new(model: &'m M, kind: IntegratorKind) -> Self {
        let nq = model.nq();
        let integrator = Integrator::new(kind, nq, 2 * nq);
        let jacobian = integrator
            .needs_jacobian()
            .then(|| JacobianWork::new(model));
        Self {
            model,
            data: model.make_data(),
            integrator,
            jacobian,
        }
    }

    /// Rebinds to another model of the same type and sizes (per-rollout parameter sets).
    pub fn set_model(&mut self, model: &'m M) {
        self.model = model;
    }

    pub fn reset(&mut self) {
        self.integrator.reset();
    }

    /// Advances `x` from step `from` to step `to` under the constant input `u`, recording at
    /// steps that are multiples of `record_every` (before stepping). On failure returns the
    /// status; `x` then holds the last good state.
    pub fn run_steps(
        &mut self,
        cfg: &RolloutConfig,
        x: &mut [f64],
        u: &[f64],
        from: usize,
        to: usize,
        rec_x: &mut [f64],
        rec_u: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), RolloutStatus> {
        let nx = x.len();
        let nu = u.len();
        let model = self.model;
        let data = &mut self.data;
        for step in from..to {
            if cfg.record_every != 0 && step % cfg.record_every == 0 {
                let j = step / cfg.record_every;
                rec_x[j * nx..(j + 1) * nx].copy_from_slice(x);
                rec_u[j * nu..(j + 1) * nu].copy_from_slice(u);
            }
            scratch[..nx].copy_from_slice(x);
            let mut rhs = ModelRhs {
                model,
                data: &mut *data,
                u,
                jacobian: self.jacobian.as_mut(),
            };
            let result = self
                .integrator
                .advance(&mut rhs, &mut scratch[..nx], cfg.dt);
            let failed_at = step + 1;
            match result {
                Ok(_) => {}
                Err(StepError::Model(_)) => {
                    return Err(RolloutStatus {
                        code: StatusCode::ModelError,
                        step: failed_at,
                    })
                }
                Err(_) => {
                    return Err(RolloutStatus {
                        code: StatusCode::StepFailure,
                        step: failed_at,
                    })
                }
            }
            let mut code = StatusCode::Ok;
            for &v in scratch[..nx].iter() {
                if !v.is_finite() {
                    code = StatusCode::NonFinite;
                    break;
                }
                if v.abs() > cfg.state_bound {
                    code = StatusCode::Diverged;
                }
            }
            if code != StatusCode::Ok {
                return Err(RolloutStatus {
                    code,
                    step: failed_at,
                });
            }
            x.copy_from_slice(&scratch[..nx]);
        }
        Ok(())
    }
}

/// Fills the records from index `from_record` on with NaN (after a failure).
pub fn poison_records(rec: &mut [f64], width: usize, from_record: usize) {
    let start = (from_record * width).min(rec.len());
    rec[start..].fill(f64::NAN);
}

/// First record index not yet written when a rollout stops at `step`.
pub fn first_unwritten_record(cfg: &RolloutConfig, step: usize) -> usize {
    if cfg.record_every == 0 {
        0
    } else {
        step.div_ceil(cfg.record_every)
    }
}

/// Runs one rollout with a Rust controller instance.
#[allow(clippy::too_many_arguments)]
pub fn run_one<M: Mechanism>(
    stepper: &mut Stepper<'_, M>,
    controller: &mut dyn ControllerInstance,
    cfg: &RolloutConfig,
    rollout: usize,
    x0: &[f64],
    slot: RolloutSlot<'_>,
    x: &mut [f64],
    u: &mut [f64],
    scratch: &mut [f64],
    cancel: &AtomicBool,
) {
    let nx = x0.len();
    let nu = u.len();
    stepper.reset();
    controller.reset(rollout, x0);
    x.copy_from_slice(x0);
    let mut status = RolloutStatus::OK;
    let mut step = 0;
    let mut k = 0;
    while step < cfg.steps {
        if cancel.load(Ordering::Relaxed) {
            status = RolloutStatus {
                code: StatusCode::Cancelled,
                step,
            };
            break;
        }
        controller.control(k, step as f64 * cfg.dt, x, u);
        if u.iter().any(|v| !v.is_finite()) {
            status = RolloutStatus {
                code: StatusCode::NonFinite,
                step,
            };
            break;
        }
        let to = (step + cfg.control_every).min(cfg.steps);
        if let Err(s) = stepper.run_steps(cfg, x, u, step, to, slot.x, slot.u, scratch) {
            status = s;
            break;
        }
        step = to;
        k += 1;
    }
    if status.code == StatusCode::Ok {
        // The final record carries the input held over the last interval (no controller call
        // after the end, so a controller with internal state is never stepped past it).
        if cfg.record_every != 0 && cfg.steps % cfg.record_every == 0 {
            let j = cfg.steps / cfg.record_every;
            slot.x[j * nx..(j + 1) * nx].copy_from_slice(x);
            slot.u[j * nu..(j + 1) * nu].copy_from_slice(u);
        }
    } else {
        let j = first_unwritten_record(cfg, status.step);
        poison_records(slot.x, nx, j);
        poison_records(slot.u, nu, j);
    }
    slot.x_final.copy_from_slice(x);
    *slot.status = status;
}

/// Batch output arrays, C-contiguous: `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`,
/// `status (N,)`.
pub struct BatchOutput<'a> {
    pub x: &'a mut [f64],
    pub u: &'a mut [f64],
    pub x_final: &'a mut [f64],
    pub status: &'a mut [RolloutStatus],
}

/// Splits batch outputs into per-rollout slots (allocates one small vector per batch).
pub fn split_slots<'a>(
    out: BatchOutput<'a>,
    nx: usize,
    nu: usize,
    n_records: usize,
) -> Vec<RolloutSlot<'a>> {
    let n = out.status.len();
    let mut x_rows: Vec<&mut [f64]> = if n_records == 0 {
        (0..n).map(|_| <&mut [f64]>::default()).collect()
    } else {
        out.x.chunks_mut(n_records * nx).collect()
    };
    let mut u_rows: Vec<&mut [f64]> = if n_records == 0 || nu == 0 {
        (0..n).map(|_| <&mut [f64]>::default()).collect()
    } else {
        out.u.chunks_mut(n_records * nu).collect()
    };
    let finals = out.x_final.chunks_mut(nx);
    let mut slots = Vec::with_capacity(n);
    for ((status, x_final), (x, u)) in out
        .status
        .iter_mut()
        .zip(finals)
        .zip(x_rows.drain(..).zip(u_rows.drain(..)))
    {
        slots.push(RolloutSlot {
            x,
            u,
            x_final,
            status,
        });
    }
    slots
}

/// Checks sizes and values shared by both batch modes; returns `N`.
pub fn check_batch<M: Mechanism>(
    models: &[M],
    cfg: &RolloutConfig,
    x0: &[f64],
    nu: usize,
    out: &BatchOutput<'_>,
) -> Result<usize, ParamError> {
    cfg.validate()?;
    let first = models
        .first()
        .ok_or_else(|| ParamError::new("models", "[]", "at least one model"))?;
    let nx = first.nx();
    if x0.is_empty() || x0.len() % nx != 0 {
        return Err(ParamError::new(
            "x0",
            format!("{} values", x0.len()),
            format!("shape (N >= 1, nx = {nx})"),
        ));
    }
    let n = x0.len() / nx;
    if models.len() != 1 && models.len() != n {
        return Err(ParamError::new(
            "models",
            format!("{} models", models.len()),
            format!("1 or N = {n}"),
        ));
    }
    if models.iter().any(|m| m.nx() != nx || m.nu() != nu) {
        return Err(ParamError::new(
            "models",
            "mixed sizes",
            format!("every model with nx = {nx}, nu = {nu}"),
        ));
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(ParamError::new(
            format!("x0[{}, {}]", i / nx, i % nx),
            x0[i],
            "a finite number",
        ));
    }
    let t = cfg.n_records();
    if out.x.len() != n * t * nx
        || out.u.len() != n * t * nu
        || out.x_final.len() != n * nx
        || out.status.len() != n
    {
        return Err(ParamError::new(
            "out",
            "wrong sizes",
            format!("x ({n}, {t}, {nx}), u ({n}, {t}, {nu}), x_final ({n}, {nx})"),
        ));
    }
    Ok(n)
}

/// A rayon pool of `threads` workers, built once per thread count and kept: building a pool
/// costs thread start-ups, which would dominate small batches.
pub fn thread_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, ParamError> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    if threads == 0 {
        return Err(ParamError::new("threads", 0, "an integer >= 1"));
    }
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(pool.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ParamError::new("threads", threads, format!("a usable thread count ({e})")))?;
    let pool = Arc::new(pool);
    pools.push((threads, pool.clone()));
    Ok(pool)
}

/// MuJoCo's default chunk: enough work per task to amortise scheduling, enough tasks to
/// balance the load.
fn min_chunk(n: usize, threads: usize) -> usize {
    (n / (10 * threads.max(1))).max(1)
}

/// Runs a batch with a Rust controller. `models` has one model (shared) or one per rollout.
/// `threads = None` uses rayon's global pool (all cores). `cancel` is polled once per control
/// period; `progress` counts finished rollouts.
pub fn run_batch<M: Mechanism>(
    models: &[M],
    controller: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
    out: BatchOutput<'_>,
    threads: Option<usize>,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) -> Result<(), ParamError> {
    let nu = controller.nu();
    let n = check_batch(models, cfg, x0, nu, &out)?;
    let nx = models[0].nx();
    if controller.nx() != nx {
        return Err(ParamError::new(
            "controller",
            format!("nx = {}", controller.nx()),
            format!("nx = {nx} (the model's state size)"),
        ));
    }
    controller.check_batch(n, cfg.n_control_steps())?;
    let mut slots = split_slots(out, nx, nu, cfg.n_records());
    if let Some(feedback) = controller.as_state_feedback() {
        let arms: Vec<&TwoLinkArm> = models.iter().filter_map(|m| m.as_two_link()).collect();
        if arms.len() == models.len() && lanes::applies(&arms, feedback, cfg) {
            let groups = n.div_ceil(4);
            let mut run = |n_threads: usize| {
                lanes::run(
                    &arms,
                    feedback,
                    x0,
                    cfg,
                    &mut slots,
                    min_chunk(groups, n_threads),
                    cancel,
                    progress,
                )
            };
            match threads {
                None => run(rayon::current_num_threads()),
                Some(t) => thread_pool(t)?.install(|| run(t)),
            }
            return Ok(());
        }
    }
    let work = |slots: &mut Vec<RolloutSlot<'_>>, n_threads: usize| {
        slots
            .par_iter_mut()
            .enumerate()
            .with_min_len(min_chunk(n, n_threads))
            .for_each_init(
                || {
                    let stepper = Stepper::new(&models[0], cfg.integrator);
                    (
                        stepper,
                        controller.instance(),
                        vec![0.0; nx],
                        vec![0.0; nu],
                        vec![0.0; nx],
                    )
                },
                |(stepper, instance, x, u, scratch), (i, slot)| {
                    stepper.set_model(&models[if models.len() == 1 { 0 } else { i }]);
                    let slot = RolloutSlot {
                        x: &mut *slot.x,
                        u: &mut *slot.u,
                        x_final: &mut *slot.x_final,
                        status: &mut *slot.status,
                    };
                    run_one(
                        stepper,
                        instance.as_mut(),
                        cfg,
                        i,
                        &x0[i * nx..(i + 1) * nx],
                        slot,
                        x,
                        u,
                        scratch,
                        cancel,
                    );
                    progress.fetch_add(1, Ordering::Relaxed);
                },
            );
    };
    match threads {
        None => work(&mut slots, rayon::current_num_threads()),
        Some(t) => thread_pool(t)?.install(|| work(&mut slots, t)),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{BoundaryCondition, UniformBeam};
    use crate::linearize::state_jacobians;
    use crate::model::chain_link::Link;
    use crate::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
    use crate::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
    use crate::model::planar_chain::PlanarChain;

    fn check_jacobian<M: Mechanism>(model: &M, u: &[f64]) {
        let nx = model.nx();
        let mut stepper = Stepper::new(model, IntegratorKind::Rosenbrock);
        let x: Vec<f64> = (0..nx).map(|i| 0.37 * ((i * 7 % 5) as f64) - 0.6).collect();
        let mut jac = vec![0.0; nx * nx];
        let mut rhs = ModelRhs {
            model,
            data: &mut stepper.data,
            u,
            jacobian: stepper.jacobian.as_mut(),
        };
        let mut f = vec![0.0; nx];
        rhs.eval(&x, &mut f).unwrap();
        assert!(rhs.jacobian(&x, &f, &mut jac).unwrap());
        let (a, _) = state_jacobians(model, &x, u).unwrap();
        let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for i in 0..nx {
            for j in 0..nx {
                let d = (jac[i * nx + j] - a[(i, j)]).abs();
                assert!(d <= 1e-13 * scale, "({i}, {j}): {d:e} of {scale:e}");
            }
        }
    }

    #[test]
    fn stepper_jacobian_is_the_exact_linearization() {
        // The implicit method's structured Jacobian (dual numbers of `M`, `h`, `B`, one `f64`
        // solve) equals `linearize::state_jacobians` (dual numbers through the whole forward
        // dynamics) to rounding: 1e-13 relative to the largest entry, for the closed-form link,
        // a flexible two-link chain with a passive joint and the flexible-joint arm.
        let beam = UniformBeam::new(1.0, 1.0, 10.0).unwrap();
        let modal = |n| {
            beam.modal_data(n, BoundaryCondition::ClampedFree, 0.01)
                .unwrap()
        };
        let params = FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            ..Default::default()
        };
        let link = FlexibleLink::new(modal(3), params).unwrap();
        check_jacobian(&link, &[0.7]);
        let chain = PlanarChain::new(
            vec![
                Link::flexible(modal(2)).with_tip(0.2, 0.01),
                Link::flexible(modal(2)).passive(),
            ],
            [0.0, -9.81],
        )
        .unwrap();
        check_jacobian(&chain, &[0.7]);
        let arm = FlexibleJointArm::single_link(
            1.0,
            1.0,
            0.5,
            0.1,
            [0.0, -9.81],
            ElasticJoint::new(0.1, 50.0),
        )
        .unwrap();
        check_jacobian(&arm, &[0.3]);
        // Explicit methods get no dual workspace.
        assert!(Stepper::new(&link, IntegratorKind::Rk4).jacobian.is_none());
    }
}
