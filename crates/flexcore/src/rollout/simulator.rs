//! A persistent batch: `N` rollouts advanced one control period per call, with inputs that the
//! caller supplies at every call (a reinforcement-learning agent, an MPC solver, a hardware
//! rig), at the cost of the batch engine's inner loop.
//!
//! Everything a step needs (model workspaces, integrators and their buffers, dual-number
//! Jacobian workspaces for the implicit methods) is made once in [`Simulator::new`]; a step
//! allocates nothing. The states live in a caller-owned `(N, nx)` buffer (the binding keeps it
//! in a numpy array that Python reads without a copy), so the simulator holds only what
//! persists between calls besides them.
//!
//! The stepping is the batch engine's own ([`advance_interval`], the same integrator calls and
//! checks as [`run_batch`](super::run_batch)): `T` calls of [`Simulator::step`] with the inputs
//! an open-loop controller would apply give `fa.rollout`'s states bit for bit, for every
//! integrator, including the adaptive one (its step-size memory persists between calls as it
//! persists between control periods of a rollout), and a reset starts a rollout afresh as a
//! new rollout would start.
//!
//! Two-link arms in the closed form under RK4 with given inputs are stepped `W` rollouts at a
//! time in the batch engine's SIMD lanes (`rollout::lanes`, the same bits as the scalar
//! stepper, at [`simd::level`](crate::simd::level)); the other cases (other
//! models, integrators, built-in controllers) step one rollout at a time.

use super::actuation::Actuator;
use super::lanes::LaneModel;
use super::outputs::OutputSet;
use super::pool::MAX_THREADS;
use super::step_team::{ChunkedRows, StepTeam};
use super::stepper::{advance_interval, ModelRhs};
use super::{check_batch, BatchOutput, RolloutConfig, RolloutStatus, StatusCode};
use crate::control::ControllerInstance;
use crate::error::ParamError;
use crate::integrate::{Integrator, IntegratorKind};
use crate::linearize::DynamicsJacobian;
use crate::model::two_link::TwoLinkConstants;
use crate::model::Mechanism;
use crate::simd::{self, Kernel, Lanes};
use rayon::prelude::*;

/// What persists of one rollout between steps (its state is a row of the caller's buffer).
struct Lane<M: Mechanism> {
    data: M::Data<f64>,
    integrator: Integrator,
    jacobian: Option<DynamicsJacobian<M>>,
    /// The held input of the current control period.
    u: Vec<f64>,
    /// The model's input saturation and delay line (inert without them).
    actuator: Actuator,
    scratch: Vec<f64>,
    out_scratch: Vec<f64>,
    status: RolloutStatus,
    /// Sample intervals since the last reset (`status.step` counts from there).
    step: usize,
    /// Control periods since the last reset (the `k` a built-in controller is called with).
    k: usize,
}

/// `(i, ((lane i, its state row), its output row))`, as the step's iterators yield them.
type LaneRows<'a, M> = (usize, ((&'a mut Lane<M>, &'a mut [f64]), &'a mut [f64]));

/// `(g, ((lanes of group g, their state rows), their output rows))` for the SIMD path.
type GroupRows<'a, M> = (usize, ((&'a mut [Lane<M>], &'a mut [f64]), &'a mut [f64]));

/// [`LaneRows`] with the rollout's controller instance.
type ControlledRows<'a, 'c, M> = (
    usize,
    (
        ((&'a mut Lane<M>, &'a mut [f64]), &'a mut [f64]),
        &'a mut Box<dyn ControllerInstance + 'c>,
    ),
);

/// One controller instance per rollout, made by the caller from one
/// [`Controller`](crate::control::Controller) and kept between steps.
pub type Instances<'c> = [Box<dyn ControllerInstance + 'c>];

/// Where a rollout's input for the coming control period comes from.
enum Input<'a, 'c> {
    Given(&'a [f64]),
    Law(&'a mut (dyn ControllerInstance + 'c)),
}

/// `N` rollouts of one model type (one shared model or one per rollout), advanced by
/// [`step`](Self::step) one control period (`cfg.control_every` sample intervals of `cfg.dt`)
/// at a time under inputs held over the period (zero-order hold).
pub struct Simulator<M: Mechanism> {
    models: Vec<M>,
    cfg: RolloutConfig,
    nx: usize,
    nu: usize,
    outputs: OutputSet,
    lanes: Vec<Lane<M>>,
    /// `(N,)` stand-in output rows when there are no outputs.
    spare: Vec<f64>,
    /// Whether [`step`](Self::step) runs the SIMD lanes: every model a closed-form two-link
    /// arm (`Mechanism::as_two_link`) with one actuation pattern, RK4, at least 4 rollouts.
    lane_path: bool,
    /// The closed-form constants of each model on the lane path (empty otherwise), taken
    /// once here rather than per lane group and step.
    arms: Vec<TwoLinkConstants>,
    /// The threads of a parallel lane-path step (see [`use_threads`](Self::use_threads)).
    team: Option<StepTeam>,
}

impl<M: Mechanism> Simulator<M> {
    /// Builds the simulator and checks everything once: `models` (1 or `N`, one size),
    /// `cfg` (`steps` and `record_every` are not used: the caller decides how long to run),
    /// `x0 (N, nx)` finite, and the `outputs` against every model. Writes nothing: the caller
    /// copies `x0` into its state buffer.
    pub fn new(
        models: Vec<M>,
        nu: usize,
        x0: &[f64],
        cfg: RolloutConfig,
        outputs: OutputSet,
    ) -> Result<Self, ParamError> {
        let cfg = RolloutConfig {
            steps: cfg.steps.max(1),
            record_every: 0,
            ..cfg
        };
        let nx = models.first().map_or(0, |m| m.nx());
        let n_guess = x0.len().checked_div(nx).unwrap_or(0);
        let mut x_final = vec![0.0; n_guess * nx];
        let mut status = vec![RolloutStatus::OK; n_guess];
        let n = check_batch(
            &models,
            &cfg,
            x0,
            nu,
            &BatchOutput {
                x: &mut [],
                u: &mut [],
                x_final: &mut x_final,
                status: &mut status,
            },
        )?;
        let nq = models[0].nq();
        let lanes = (0..n)
            .map(|i| {
                let model = &models[if models.len() == 1 { 0 } else { i }];
                let integrator = Integrator::new(cfg.integrator, nq, nx);
                let jacobian = integrator
                    .needs_jacobian()
                    .then(|| DynamicsJacobian::new(model));
                Lane {
                    data: model.make_data(),
                    integrator,
                    jacobian,
                    u: vec![0.0; nu],
                    actuator: Actuator::new(model),
                    scratch: vec![0.0; nx],
                    out_scratch: vec![0.0; outputs.scratch_len()],
                    status: RolloutStatus::OK,
                    step: 0,
                    k: 0,
                }
            })
            .collect();
        let pattern = models[0]
            .as_two_link()
            .map(|a| a.constants().input_of_joint);
        // Fewer rollouts than the narrowest lane group (4) step faster one at a time: a group
        // would compute its padding lanes too (measured: N = 1 took 3.5 us per step in lanes
        // against 2.2 us in the scalar stepper).
        let lane_path = cfg.integrator == IntegratorKind::Rk4
            && n >= 4
            && pattern.is_some()
            && models
                .iter()
                .all(|m| m.as_two_link().map(|a| a.constants().input_of_joint) == pattern);
        let arms = if lane_path {
            models
                .iter()
                .filter_map(|m| m.as_two_link().map(|a| a.constants()))
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            models,
            cfg,
            nx,
            nu,
            outputs,
            lanes,
            spare: vec![0.0; n],
            lane_path,
            arms,
            team: None,
        })
    }

    /// Runs the parallel steps of the SIMD lane path ([`step`](Self::step) with `parallel`)
    /// on `threads` threads: the calling thread and `threads - 1` helper threads that the
    /// simulator owns, instead of the current rayon pool. The caller steps lane groups itself
    /// alongside the helpers (nobody waits for a wake-up while groups are left), and a helper
    /// spins briefly between back-to-back steps, then parks. The results are the same bits
    /// for any `threads` (each lane group's work depends only on its index). Without lanes,
    /// or with `threads = 1`, nothing changes.
    pub fn use_threads(&mut self, threads: usize) -> Result<(), ParamError> {
        if threads == 0 || threads > MAX_THREADS {
            return Err(ParamError::new(
                "threads",
                threads,
                format!("an integer in 1..={MAX_THREADS}"),
            ));
        }
        self.team = None;
        if self.lane_path && threads > 1 {
            let team = StepTeam::new(threads).map_err(|e| {
                ParamError::new(
                    "threads",
                    threads,
                    format!("a startable thread count ({e})"),
                )
            })?;
            self.team = Some(team);
        }
        Ok(())
    }

    /// Threads of a parallel lane-path step when [`use_threads`](Self::use_threads) made a
    /// team for it (`None`: a parallel step uses the current rayon pool).
    pub fn team_threads(&self) -> Option<usize> {
        self.team.as_ref().map(StepTeam::threads)
    }

    pub fn n_rollouts(&self) -> usize {
        self.lanes.len()
    }
    pub fn nx(&self) -> usize {
        self.nx
    }
    pub fn nu(&self) -> usize {
        self.nu
    }
    /// Outputs per rollout evaluated after every step (`ny`).
    pub fn ny(&self) -> usize {
        self.outputs.ny()
    }
    pub fn output_labels(&self) -> &[String] {
        self.outputs.labels()
    }
    pub fn config(&self) -> &RolloutConfig {
        &self.cfg
    }
    /// Whether [`step`](Self::step) runs the SIMD lanes (a state update costs about a third
    /// of the scalar stepper's there, so the binding spreads smaller batches over threads).
    pub fn uses_lanes(&self) -> bool {
        self.lane_path
    }

    /// Status of rollout `i` (`step` counts sample intervals since its last reset).
    pub fn status(&self, i: usize) -> RolloutStatus {
        self.lanes[i].status
    }

    /// Sample intervals rollout `i` has advanced since its last reset.
    pub fn steps_taken(&self, i: usize) -> usize {
        self.lanes[i].step
    }

    /// Advances every live rollout by one control period under `u (N, nu)`, updating the
    /// states `x (N, nx)` in place and writing the outputs `y (N, ny)` (NaN for a failed
    /// rollout). A rollout whose input is not finite, or whose state fails (see
    /// [`RolloutStatus`]), stops with its status set and keeps its last good state; the others
    /// carry on. `parallel` spreads the rollouts over the current rayon pool, or on the lane
    /// path over the threads of [`use_threads`](Self::use_threads) (the results do not depend
    /// on it).
    pub fn step(&mut self, x: &mut [f64], u: &[f64], y: &mut [f64], parallel: bool) {
        let (nx, nu, ny) = (self.nx, self.nu, self.outputs.ny());
        let n = self.lanes.len();
        assert!(x.len() == n * nx && u.len() == n * nu && y.len() == n * ny);
        // Without outputs the rows come from `spare` (`chunks_mut` needs a non-zero size).
        let (y, width) = if ny == 0 {
            (&mut self.spare[..], 1)
        } else {
            (y, ny)
        };
        let (models, cfg, outputs) = (&self.models, &self.cfg, &self.outputs);
        if self.lane_path {
            let arms = &self.arms[..];
            let level = simd::level();
            let w = level.width();
            let group = |(g, ((lanes, xg), yg)): GroupRows<'_, M>| {
                let first = g * w;
                let len = lanes.len();
                let kernel = SimGroup {
                    models,
                    arms,
                    cfg,
                    outputs,
                    first,
                    lanes,
                    x: xg,
                    u: &u[first * nu..(first + len) * nu],
                    y: yg,
                    ny,
                };
                simd::dispatch(level, kernel);
            };
            if let (true, Some(team)) = (parallel, &self.team) {
                // Chunks of whole lane groups, about 16 a thread: small enough that a thread
                // which starts late only shortens its share, large enough for few claims.
                let groups = n.div_ceil(w);
                let per_chunk = (groups / (16 * team.threads())).max(1);
                let rows = per_chunk * w;
                let lanes = ChunkedRows::new(&mut self.lanes[..], rows);
                let xs = ChunkedRows::new(x, rows * nx);
                let ys = ChunkedRows::new(y, rows * width);
                team.run(groups.div_ceil(per_chunk), &|c| {
                    // SAFETY: `run` hands out every chunk index once per call.
                    let (lanes, xc, yc) = unsafe { (lanes.chunk(c), xs.chunk(c), ys.chunk(c)) };
                    lanes
                        .chunks_mut(w)
                        .zip(xc.chunks_mut(w * nx))
                        .zip(yc.chunks_mut(w * width))
                        .enumerate()
                        .for_each(|(j, rows)| group((c * per_chunk + j, rows)));
                });
            } else if parallel {
                self.lanes
                    .par_chunks_mut(w)
                    .zip(x.par_chunks_mut(w * nx))
                    .zip(y.par_chunks_mut(w * width))
                    .enumerate()
                    .for_each(group);
            } else {
                self.lanes
                    .chunks_mut(w)
                    .zip(x.chunks_mut(w * nx))
                    .zip(y.chunks_mut(w * width))
                    .enumerate()
                    .for_each(group);
            }
            return;
        }
        let work = |(i, ((lane, xi), yi)): LaneRows<'_, M>| {
            let model = &models[if models.len() == 1 { 0 } else { i }];
            let input = Input::Given(&u[i * nu..(i + 1) * nu]);
            step_lane(model, cfg, outputs, lane, xi, input, &mut yi[..ny]);
        };
        if parallel {
            self.lanes
                .par_iter_mut()
                .zip(x.par_chunks_mut(nx))
                .zip(y.par_chunks_mut(width))
                .enumerate()
                .for_each(work);
        } else {
            self.lanes
                .iter_mut()
                .zip(x.chunks_mut(nx))
                .zip(y.chunks_mut(width))
                .enumerate()
                .for_each(work);
        }
    }

    /// [`step`](Self::step) with the inputs of built-in controller instances, one per
    /// rollout: instance `i` is asked for `u` at the start of every control period of rollout
    /// `i` (`k` counting periods and `t = steps * dt` the time since its last reset), as
    /// [`run_batch`](super::run_batch) asks it, so the trajectories are the batch engine's.
    pub fn step_controlled(
        &mut self,
        x: &mut [f64],
        instances: &mut Instances<'_>,
        y: &mut [f64],
        parallel: bool,
    ) {
        let (nx, ny) = (self.nx, self.outputs.ny());
        let n = self.lanes.len();
        assert!(x.len() == n * nx && instances.len() == n && y.len() == n * ny);
        let (y, width) = if ny == 0 {
            (&mut self.spare[..], 1)
        } else {
            (y, ny)
        };
        let (models, cfg, outputs) = (&self.models, &self.cfg, &self.outputs);
        let work = |(i, (((lane, xi), yi), c)): ControlledRows<'_, '_, M>| {
            let model = &models[if models.len() == 1 { 0 } else { i }];
            step_lane(
                model,
                cfg,
                outputs,
                lane,
                xi,
                Input::Law(c.as_mut()),
                &mut yi[..ny],
            );
        };
        if parallel {
            self.lanes
                .par_iter_mut()
                .zip(x.par_chunks_mut(nx))
                .zip(y.par_chunks_mut(width))
                .zip(instances.par_iter_mut())
                .enumerate()
                .for_each(work);
        } else {
            self.lanes
                .iter_mut()
                .zip(x.chunks_mut(nx))
                .zip(y.chunks_mut(width))
                .zip(instances.iter_mut())
                .enumerate()
                .for_each(work);
        }
    }

    /// Starts rollouts afresh from `x0 (N, nx)`: every rollout, or those with `mask[i]`. The
    /// selected rows of `x0` must be finite (checked before anything changes); they are
    /// copied into `x` and their outputs into `y`; their controller instances, if given, are
    /// reset for their rollout index at their new state.
    pub fn reset(
        &mut self,
        x: &mut [f64],
        x0: &[f64],
        mask: Option<&[bool]>,
        y: &mut [f64],
        mut instances: Option<&mut Instances<'_>>,
    ) -> Result<(), ParamError> {
        let (nx, ny, n) = (self.nx, self.outputs.ny(), self.lanes.len());
        if x0.len() != n * nx {
            return Err(ParamError::new(
                "x0",
                format!("{} values", x0.len()),
                format!("shape (N = {n}, nx = {nx})"),
            ));
        }
        if let Some(m) = mask {
            if m.len() != n {
                return Err(ParamError::new(
                    "mask",
                    format!("{} values", m.len()),
                    format!("shape (N = {n},)"),
                ));
            }
        }
        let selected = |i: usize| mask.is_none_or(|m| m[i]);
        if let Some(k) = (0..n * nx).find(|&k| selected(k / nx) && !x0[k].is_finite()) {
            return Err(ParamError::new(
                format!("x0[{}, {}]", k / nx, k % nx),
                x0[k],
                "a finite number",
            ));
        }
        for (i, lane) in self.lanes.iter_mut().enumerate() {
            if !selected(i) {
                continue;
            }
            let model = &self.models[if self.models.len() == 1 { 0 } else { i }];
            lane.integrator.reset();
            lane.status = RolloutStatus::OK;
            lane.step = 0;
            lane.k = 0;
            lane.u.fill(0.0);
            lane.actuator.reset();
            let xi = &mut x[i * nx..(i + 1) * nx];
            xi.copy_from_slice(&x0[i * nx..(i + 1) * nx]);
            if let Some(c) = instances.as_deref_mut() {
                c[i].reset(i, xi);
            }
            self.outputs.eval(
                model,
                &mut lane.data,
                xi,
                &mut lane.out_scratch,
                &mut y[i * ny..(i + 1) * ny],
            );
        }
        Ok(())
    }
}

/// One control period of one rollout (see [`Simulator::step`]).
fn step_lane<M: Mechanism>(
    model: &M,
    cfg: &RolloutConfig,
    outputs: &OutputSet,
    lane: &mut Lane<M>,
    x: &mut [f64],
    input: Input<'_, '_>,
    y: &mut [f64],
) {
    if lane.status.code != StatusCode::Ok {
        return;
    }
    match input {
        Input::Given(u) => lane.u.copy_from_slice(u),
        Input::Law(c) => c.control(lane.k, lane.step as f64 * cfg.dt, x, &mut lane.u),
    }
    lane.k += 1;
    if lane.u.iter().any(|v| !v.is_finite()) {
        lane.status = RolloutStatus {
            code: StatusCode::NonFinite,
            step: lane.step,
        };
    } else {
        lane.actuator.apply(model, &mut lane.u);
        let to = lane.step + cfg.control_every;
        while lane.step < to {
            let rhs = ModelRhs {
                model,
                data: &mut lane.data,
                u: &lane.u,
                jacobian: lane.jacobian.as_mut(),
                force: None,
            };
            if let Err(s) = advance_interval(
                rhs,
                &mut lane.integrator,
                cfg,
                x,
                lane.step,
                &mut lane.scratch,
            ) {
                lane.status = s;
                break;
            }
            lane.step += 1;
        }
    }
    if lane.status.code == StatusCode::Ok {
        outputs.eval(model, &mut lane.data, x, &mut lane.out_scratch, y);
    } else {
        y.fill(f64::NAN);
    }
}

/// One control period of a group of up to `W` rollouts in SIMD lanes, with given inputs: the
/// same bits, statuses and step counts as [`step_lane`] rollout by rollout. A short group is
/// padded with copies of its last rollout (computed, never written back).
struct SimGroup<'a, M: Mechanism> {
    models: &'a [M],
    /// `models`' closed-form constants, one per model.
    arms: &'a [TwoLinkConstants],
    cfg: &'a RolloutConfig,
    outputs: &'a OutputSet,
    /// Index of the group's first rollout.
    first: usize,
    lanes: &'a mut [Lane<M>],
    /// `(len, 4)` state rows.
    x: &'a mut [f64],
    /// `(len, nu)` inputs.
    u: &'a [f64],
    /// `(len, ny)` output rows (`(len, 1)` stand-ins when `ny = 0`).
    y: &'a mut [f64],
    ny: usize,
}

impl<M: Mechanism> Kernel for SimGroup<'_, M> {
    type Output = ();

    #[inline(always)]
    fn run<const W: usize>(self) {
        let Self {
            models,
            arms,
            cfg,
            outputs,
            first,
            lanes,
            x,
            u,
            y,
            ny,
        } = self;
        let len = lanes.len();
        let nu = u.len() / len;
        let width = y.len() / len;
        let model_of = |i: usize| &models[if models.len() == 1 { 0 } else { first + i }];
        // Rollouts that take part (the others stopped earlier and are left as they are).
        let mut active = [false; W];
        for (l, lane) in lanes.iter_mut().enumerate() {
            if lane.status.code != StatusCode::Ok {
                continue;
            }
            active[l] = true;
            // Read in place (the scalar path's held input `lane.u` is not needed here).
            lane.k += 1;
            if u[l * nu..(l + 1) * nu].iter().any(|v| !v.is_finite()) {
                lane.status = RolloutStatus {
                    code: StatusCode::NonFinite,
                    step: lane.step,
                };
            }
        }
        let src = |l: usize| l.min(len - 1);
        let mut live: [bool; W] =
            std::array::from_fn(|l| lanes[src(l)].status.code == StatusCode::Ok);
        if live[..len].iter().any(|&a| a) {
            let arm = |l: usize| arms[if arms.len() == 1 { 0 } else { first + src(l) }];
            let model = LaneModel::<W>::new(&std::array::from_fn(arm));
            let mut xl: [Lanes<W>; 4] =
                std::array::from_fn(|i| Lanes::new(std::array::from_fn(|l| x[src(l) * 4 + i])));
            let ul: [Lanes<W>; 2] = std::array::from_fn(|r| {
                Lanes::new(std::array::from_fn(|l| {
                    if r < nu {
                        u[src(l) * nu + r]
                    } else {
                        0.0
                    }
                }))
            });
            let (h, bound) = (Lanes::splat(cfg.dt), Lanes::splat(cfg.state_bound));
            let mut done = [0usize; W];
            let mut all_live = live.iter().all(|&a| a);
            for s in 0..cfg.control_every {
                let was_live = live;
                if let Some(codes) = model.step_checked(&mut xl, &ul, h, bound, &mut live, all_live)
                {
                    for l in 0..len {
                        if codes[l] != StatusCode::Ok {
                            lanes[l].status = RolloutStatus {
                                code: codes[l],
                                step: lanes[l].step + s + 1,
                            };
                        }
                    }
                    all_live = live.iter().all(|&a| a);
                }
                for l in 0..W {
                    if was_live[l] && live[l] {
                        done[l] = s + 1;
                    }
                }
                if !live[..len].iter().any(|&a| a) {
                    break;
                }
            }
            for l in 0..len {
                if active[l] && u[l * nu..(l + 1) * nu].iter().all(|v| v.is_finite()) {
                    lanes[l].step += done[l];
                    for i in 0..4 {
                        x[l * 4 + i] = xl[i].0[l];
                    }
                }
            }
        }
        if ny == 0 {
            // No outputs: nothing to evaluate or mark (the rows are stand-ins).
            return;
        }
        for (l, lane) in lanes.iter_mut().enumerate() {
            if !active[l] {
                continue;
            }
            let yl = &mut y[l * width..l * width + ny];
            if lane.status.code == StatusCode::Ok {
                let xi = &x[l * 4..(l + 1) * 4];
                outputs.eval(model_of(l), &mut lane.data, xi, &mut lane.out_scratch, yl);
            } else {
                yl.fill(f64::NAN);
            }
        }
    }
}
