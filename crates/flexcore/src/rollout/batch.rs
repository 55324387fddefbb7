//! Batches with a Rust controller: output slots, the per-rollout loop, and the parallel run.

use super::lane_control::{lane_law_of, LaneController, PopulationLaw};
use super::lane_driver::{self, LanePath};
use super::lane_instances::PerLaneInstances;
use super::outputs::OutputSet;
use super::pool::{min_chunk, thread_pool};
use super::{
    first_unwritten_record, lanes, lanes_chain, lanes_flexible, lanes_flexible_joint,
    poison_records, RolloutConfig, RolloutStatus, StatusCode, Stepper,
};
use crate::control::{Controller, ControllerInstance, LaneForm, StateFeedback};
use crate::error::ParamError;
use crate::model::flexible_joint::FlexibleJointArm;
use crate::model::flexible_link::FlexibleLink;
use crate::model::planar_chain::PlanarChain;
use crate::model::two_link::TwoLinkArm;
use crate::model::Mechanism;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Output buffers of one rollout, rows of the batch arrays.
pub struct RolloutSlot<'a> {
    /// `(T, nx)` records.
    pub x: &'a mut [f64],
    /// `(T, nu)` records.
    pub u: &'a mut [f64],
    /// `(nx,)` final (or last good) state.
    pub x_final: &'a mut [f64],
    pub status: &'a mut RolloutStatus,
    /// `(T, ny)` recorded outputs (empty without outputs).
    pub y: &'a mut [f64],
}

impl RolloutSlot<'_> {
    /// Fills `y` with `outputs` at the recorded states of this finished rollout (see
    /// [`OutputSet::record`]; `data`, `scratch`: the worker's buffers). Allocation-free.
    pub fn record_outputs<M: Mechanism>(
        &mut self,
        outputs: &OutputSet,
        model: &M,
        data: &mut M::Data<f64>,
        scratch: &mut [f64],
        cfg: &RolloutConfig,
    ) {
        outputs.record(model, data, scratch, cfg, *self.status, self.x, self.y);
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
    controller.reset(cfg.first_rollout + rollout, x0);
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
        stepper.actuate(u);
        if let Some(f) = controller.generalized_force() {
            stepper.set_generalized_force(f);
        }
        let to = (step + cfg.control_every).min(cfg.steps);
        if let Err(s) =
            stepper.run_steps_cancellable(cfg, x, u, step, to, slot.x, slot.u, scratch, cancel)
        {
            status = s;
            break;
        }
        step = to;
        k += 1;
    }
    if status.code == StatusCode::Ok {
        // The final record carries the input held over the last interval (no controller call
        // after the end, so a controller with internal state is never stepped past it).
        if cfg.record_every != 0 && cfg.steps.is_multiple_of(cfg.record_every) {
            let j = cfg.steps / cfg.record_every;
            slot.x[j * nx..(j + 1) * nx].copy_from_slice(x);
            slot.u[j * nu..(j + 1) * nu].copy_from_slice(u);
        }
    } else if status.code != StatusCode::Cancelled {
        // A cancelled batch is discarded by its caller (Ctrl-C raises), so its tail is left
        // as it is: filling gigabytes of records with NaN would delay the interrupt.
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

/// Splits batch outputs and the `(N, T, ny)` recorded outputs `y` into per-rollout slots
/// (allocates one small vector per batch).
pub fn split_slots<'a>(
    out: BatchOutput<'a>,
    y: &'a mut [f64],
    nx: usize,
    nu: usize,
    ny: usize,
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
    let mut y_rows: Vec<&mut [f64]> = if n_records == 0 || ny == 0 {
        (0..n).map(|_| <&mut [f64]>::default()).collect()
    } else {
        y.chunks_mut(n_records * ny).collect()
    };
    let finals = out.x_final.chunks_mut(nx);
    let mut slots = Vec::with_capacity(n);
    for (((status, x_final), (x, u)), y) in out
        .status
        .iter_mut()
        .zip(finals)
        .zip(x_rows.drain(..).zip(u_rows.drain(..)))
        .zip(y_rows.drain(..))
    {
        slots.push(RolloutSlot {
            x,
            u,
            x_final,
            status,
            y,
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
    if x0.is_empty() || !x0.len().is_multiple_of(nx) {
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

/// Runs a batch with a Rust controller. `models` has one model (shared) or one per rollout.
/// `threads = None` uses rayon's global pool (all cores). `cancel` is polled before every
/// step; a cancelled rollout has status `Cancelled` and its records after that step are left
/// unwritten (zero), not NaN: the caller discards a cancelled batch. `progress` counts
/// finished rollouts.
#[allow(clippy::too_many_arguments)]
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
    let none = OutputSet::none();
    run_batch_recording(
        models,
        controller,
        x0,
        cfg,
        out,
        (&none, &mut []),
        threads,
        cancel,
        progress,
    )
}

/// [`run_batch`] that also records `outputs` into `y (N, T, ny)`, evaluated from each
/// rollout's recorded states in the worker task that ran it.
#[allow(clippy::too_many_arguments)]
pub fn run_batch_recording<M: Mechanism>(
    models: &[M],
    controller: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
    out: BatchOutput<'_>,
    (outputs, y): (&OutputSet, &mut [f64]),
    threads: Option<usize>,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) -> Result<(), ParamError> {
    let nu = controller.nu();
    let n = check_batch(models, cfg, x0, nu, &out)?;
    let nx = models[0].nx();
    let (ny, t) = (outputs.ny(), cfg.n_records());
    if y.len() != n * t * ny {
        return Err(ParamError::new(
            "y",
            format!("{} values", y.len()),
            format!("shape ({n}, {t}, {ny})"),
        ));
    }
    if controller.nx() != nx {
        return Err(ParamError::new(
            "controller",
            format!("nx = {}", controller.nx()),
            format!("nx = {nx} (the model's state size)"),
        ));
    }
    if controller.has_generalized_force() && models[0].n_extra() > 0 {
        // The disturbance sizes its force `nx / 2` and the engine adds it to `qdd`: both
        // assume `x = [q, qdot]`.
        let (name, value) = models[0].extra_states_parameter();
        return Err(ParamError::new(
            name,
            value,
            "none (0) with generalized-force disturbances (channel 2), which need x = [q, qdot]",
        ));
    }
    controller.check_batch(cfg.study_size(n)?, cfg.n_control_steps())?;
    let mut slots = split_slots(out, y, nx, nu, ny, t);
    let batch = LaneBatch {
        x0,
        cfg,
        outputs,
        threads,
        cancel,
        progress,
    };
    // A plain state feedback, one folded from saturations, or a population of either kind
    // of lane law (a tuning generation) in SIMD laws; any other controller through its scalar
    // instances lane by lane, unless it gives a force the lane kernels do not take.
    let on_lanes = if !lanes_enabled() {
        None
    } else if let Some(feedback) = controller.as_state_feedback() {
        batch.try_lanes(models, feedback, feedback, &mut slots)
    } else if let Some(LaneForm::Feedback(feedback)) = controller.lane_form() {
        batch.try_lanes(models, &feedback, &feedback, &mut slots)
    } else {
        match lane_law_of(controller) {
            Some(PopulationLaw::Feedback(p)) => {
                batch.try_lanes(models, p.representative(), &p, &mut slots)
            }
            Some(PopulationLaw::Mlp(p)) => {
                let sizes = StateFeedback::zero(nx, nu);
                batch.try_lanes(models, &sizes, &p, &mut slots)
            }
            None if controller.has_generalized_force() => None,
            None => {
                let sizes = StateFeedback::zero(nx, nu);
                batch.try_lanes(models, &sizes, &PerLaneInstances(controller), &mut slots)
            }
        }
    };
    if let Some(done) = on_lanes {
        return done;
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
                        models[0].make_data(),
                        vec![0.0; outputs.scratch_len()],
                    )
                },
                |(stepper, instance, x, u, scratch, out_data, out_scratch), (i, slot)| {
                    let model = &models[if models.len() == 1 { 0 } else { i }];
                    stepper.set_model(model);
                    let run_slot = RolloutSlot {
                        x: &mut *slot.x,
                        u: &mut *slot.u,
                        x_final: &mut *slot.x_final,
                        status: &mut *slot.status,
                        y: &mut [],
                    };
                    run_one(
                        stepper,
                        instance.as_mut(),
                        cfg,
                        i,
                        &x0[i * nx..(i + 1) * nx],
                        run_slot,
                        x,
                        u,
                        scratch,
                        cancel,
                    );
                    slot.record_outputs(outputs, model, out_data, out_scratch, cfg);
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

/// Whether batches may take the SIMD lane path: yes unless the environment variable
/// `FLEXARM_LANES` is `off` (read at every batch), which runs every batch on the scalar engine,
/// e.g. to measure the lanes against it (the two give the same bits).
fn lanes_enabled() -> bool {
    std::env::var_os("FLEXARM_LANES").is_none_or(|v| v != "off")
}

/// A batch's inputs and controls other than the models, the controller and the slots.
struct LaneBatch<'a> {
    x0: &'a [f64],
    cfg: &'a RolloutConfig,
    outputs: &'a OutputSet,
    threads: Option<usize>,
    cancel: &'a AtomicBool,
    progress: &'a AtomicUsize,
}

impl LaneBatch<'_> {
    /// Runs the batch on the lane path of its model type under `ctrl`, if the model kernel
    /// serves the batch (`sizes`: a state feedback of `ctrl`'s sizes, for the kernels' tests);
    /// `None` when it does not.
    fn try_lanes<M: Mechanism, C: LaneController>(
        &self,
        models: &[M],
        sizes: &StateFeedback,
        ctrl: &C,
        slots: &mut [RolloutSlot<'_>],
    ) -> Option<Result<(), ParamError>> {
        let cfg = self.cfg;
        let arms: Vec<&TwoLinkArm> = models.iter().filter_map(|m| m.as_two_link()).collect();
        if arms.len() == models.len() && lanes::applies(&arms, sizes, cfg) {
            return Some(self.run_lanes(&arms, ctrl, slots));
        }
        let links: Vec<&FlexibleLink> =
            models.iter().filter_map(|m| m.as_flexible_link()).collect();
        if links.len() == models.len() && lanes_flexible::applies(&links, sizes, cfg) {
            return Some(self.run_lanes(&links, ctrl, slots));
        }
        let chains: Vec<&PlanarChain> = models.iter().filter_map(|m| m.as_planar_chain()).collect();
        if chains.len() == models.len() && lanes_chain::applies(&chains, sizes, cfg) {
            return Some(self.run_lanes(&chains, ctrl, slots));
        }
        let arms: Vec<&FlexibleJointArm> = models
            .iter()
            .filter_map(|m| m.as_flexible_joint_arm())
            .collect();
        if arms.len() == models.len() && lanes_flexible_joint::applies(&arms, sizes, cfg) {
            return Some(self.run_lanes(&arms, ctrl, slots));
        }
        None
    }

    /// Runs the batch on the SIMD lane path of `M` ([`lane_driver::run`]) on the current rayon
    /// pool (`threads = None`) or on the cached pool of `t` threads.
    fn run_lanes<M: LanePath, C: LaneController>(
        &self,
        models: &[&M],
        ctrl: &C,
        slots: &mut [RolloutSlot<'_>],
    ) -> Result<(), ParamError> {
        let groups = (self.x0.len() / models[0].nx()).div_ceil(models[0].lane_level().width());
        let mut work = |n_threads: usize| {
            lane_driver::run(
                models,
                ctrl,
                self.x0,
                self.cfg,
                self.outputs,
                slots,
                min_chunk(groups, n_threads),
                self.cancel,
                self.progress,
            )
        };
        match self.threads {
            None => work(rayon::current_num_threads()),
            Some(t) => thread_pool(t)?.install(|| work(t)),
        }
        Ok(())
    }
}
