//! The SIMD batch driver shared by every model with a lane kernel: `W` rollouts at a time in
//! [`Lanes<W>`] (4 on baseline x86-64 and AVX2, 16 on AVX-512), the kernel compiled per level
//! and chosen at run time by [`simd::level`](crate::simd::level).
//!
//! A model brings its RK4 step over lanes ([`LaneStep`], built per group by [`LanePath`]), a
//! controller its law over lanes ([`LaneController`]: a SIMD law mirroring its scalar
//! evaluation, or its scalar instances lane by lane, `lane_instances`); the
//! driver does the rest as [`run_one`](super::run_one) does it for one rollout: the records, the checks after each step,
//! the failures, the statuses, the NaN tails, cancellation, the outputs and the thread split.
//! So a rollout gives the same bits whichever path, width or CPU level runs it
//! (`tests/flexcore/lanes*.rs` check this bit for bit against `run_one` at every level).
//!
//! Rollouts are grouped by index (`W g .. W g + W - 1`), never by thread, so results do not
//! depend on the thread count. A short last group is padded with copies of its last rollout,
//! whose results are discarded. A lane that fails stops (its state is frozen at the last good
//! value, later records are NaN) while the others go on. The common case (every lane live and
//! fine) is decided with vector masks; the per-lane bookkeeping runs only when some lane fails.

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_control::{LaneController, LaneLaw};
use super::outputs::OutputSet;
use super::{
    first_unwritten_record, poison_records, RolloutConfig, RolloutSlot, RolloutStatus, StatusCode,
};
use crate::model::Mechanism;
use crate::simd::{self, Kernel, Lanes, Mask};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Per-lane outcome of a model's step: fine.
pub(super) const OK: u8 = 0;
/// Per-lane outcome: a stage state or derivative overflowed (the scalar `NonFinite`).
pub(super) const NON_FINITE: u8 = 1;
/// Per-lane outcome: the mass matrix is not positive definite (the scalar `ModelError`).
pub(super) const NOT_SPD: u8 = 2;

/// A model's RK4 step over `W` rollouts.
pub(super) trait LaneStep<const W: usize> {
    /// One RK4 step of `x` (`nx` lanes) under the held inputs `u` (`nu` lanes), in place,
    /// mirroring `integrate::explicit::step` with the model's scalar forward dynamics. `None`
    /// when every lane is fine, else per lane [`OK`], [`NON_FINITE`] or [`NOT_SPD`] (the failure
    /// of the lane's first failing stage, as the scalar integrator reports it).
    fn rk4(&mut self, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]>;

    /// The state's length (lanes) where the kernel fixes it, so that the driver's copies of a
    /// state are a few register moves, not a `memcpy` call per step (in a profile of the
    /// Acrobot's portable build a sixth of the samples fell just after that call). `None`: the
    /// length of the buffers given.
    #[inline(always)]
    fn state_len(&self) -> Option<usize> {
        None
    }
}

/// A model type with a lane kernel.
pub(super) trait LanePath: Mechanism {
    /// The kernel of one group, borrowing its constants and buffers from worker scratch.
    type Step<'a, const W: usize>: LaneStep<W>
    where
        Self: 'a;

    /// The SIMD level this model's kernel runs at: [`simd::level`], for every model (a
    /// kernel that ran faster at another level would say so here).
    fn lane_level(&self) -> simd::Level {
        simd::level()
    }

    /// Lanes of worker scratch [`load`](Self::load) takes (the same for every model of a
    /// batch that the model's `applies` test let onto the lane path).
    fn scratch_lanes(&self) -> usize;

    /// The kernel of the `W` models of one group (`scratch`: [`scratch_lanes`] lanes).
    ///
    /// [`scratch_lanes`]: Self::scratch_lanes
    fn load<'a, const W: usize>(
        models: &[&'a Self; W],
        scratch: &'a mut [Lanes<W>],
    ) -> Self::Step<'a, W>;
}

/// Hands out the next `lens[k]` elements of `scratch` as buffer `k`, in order; `scratch` keeps
/// the rest. The one layout of worker scratch into a kernel's buffers (the driver's own and
/// every [`LanePath::load`]), so a kernel lists its buffers' sizes once.
#[inline(always)]
pub(super) fn take_buffers<'a, T, const K: usize>(
    scratch: &mut &'a mut [T],
    lens: [usize; K],
) -> [&'a mut [T]; K] {
    lens.map(|len| {
        let (buffer, rest) = std::mem::take(scratch).split_at_mut(len);
        *scratch = rest;
        buffer
    })
}

/// One checked step of the live lanes of `x` (`next`: a buffer of `x`'s length), with the
/// scalar path's checks (`advance_interval`): `None` when every lane was live and is fine (the
/// common case, decided with vector masks; `all_live` says whether every lane is live). Else
/// the new status code per lane (`Ok` for lanes that go on or were already stopped): a lane
/// that fails is cleared in `live` and keeps its last good state; live lanes advance.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn step_checked<const W: usize>(
    kernel: &mut impl LaneStep<W>,
    x: &mut [Lanes<W>],
    next: &mut [Lanes<W>],
    u: &[Lanes<W>],
    h: Lanes<W>,
    bound: Lanes<W>,
    live: &mut [bool; W],
    all_live: bool,
) -> Option<[StatusCode; W]> {
    let n = kernel.state_len().unwrap_or(x.len());
    let (x, next) = (&mut x[..n], &mut next[..n]);
    next.copy_from_slice(x);
    let model_failed = kernel.rk4(next, u, h);
    if all_live && model_failed.is_none() {
        let mut fine = Mask::splat(true);
        for v in next.iter() {
            // `|v| <= bound` is false for NaN.
            fine = fine & v.is_finite() & v.abs().simd_le(bound);
        }
        if fine.all() {
            x.copy_from_slice(next);
            return None;
        }
    }
    let model_failed = model_failed.unwrap_or([OK; W]);
    let bound = bound.0[0];
    let mut codes = [StatusCode::Ok; W];
    for l in 0..W {
        if !live[l] {
            continue;
        }
        codes[l] = if model_failed[l] == NON_FINITE {
            StatusCode::NonFinite
        } else if model_failed[l] == NOT_SPD {
            StatusCode::ModelError
        } else {
            let mut code = StatusCode::Ok;
            for v in next.iter().map(|v| v.0[l]) {
                if !v.is_finite() {
                    code = StatusCode::NonFinite;
                    break;
                }
                if v.abs() > bound {
                    code = StatusCode::Diverged;
                }
            }
            code
        };
        if codes[l] != StatusCode::Ok {
            live[l] = false;
        }
    }
    let keep = Mask::from_bools(*live);
    for (old, new) in x.iter_mut().zip(next.iter()) {
        *old = keep.select(*new, *old);
    }
    Some(codes)
}

/// Writes record `j` (`x` and `u`) of every live lane into its rollout's row.
#[inline(always)]
fn write_record<const W: usize>(
    slots: &mut [RolloutSlot<'_>],
    live: &[bool; W],
    x: &[Lanes<W>],
    u: &[Lanes<W>],
    j: usize,
) {
    let (nx, nu) = (x.len(), u.len());
    for (l, slot) in slots.iter_mut().enumerate() {
        if live[l] {
            let row = &mut slot.x[j * nx..(j + 1) * nx];
            for i in 0..nx {
                row[i] = x[i].0[l];
            }
            let row = &mut slot.u[j * nu..(j + 1) * nu];
            for r in 0..nu {
                row[r] = u[r].0[l];
            }
            prefetch_ahead(slot.x, (j + 1) * nx);
            prefetch_ahead(slot.u, (j + 1) * nu);
        }
    }
}

/// Asks for the cache line `PREFETCH_BYTES` past `row[at]`, where this rollout's later records
/// go. A group writes one row per lane, `W` interleaved streams a few doubles per step each,
/// which the hardware prefetchers follow poorly: the stores then miss and fill the store buffer,
/// stalling the arithmetic (docs/performance.md, "Where the time goes": recording every step
/// costs the Acrobot about a quarter of its rate).
#[inline(always)]
fn prefetch_ahead(row: &[f64], at: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let ahead = at + PREFETCH_BYTES / 8;
        if ahead < row.len() {
            // SAFETY: a prefetch reads nothing architecturally; the address is inside `row`.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    row.as_ptr().add(ahead).cast(),
                )
            }
        }
    }
}

/// 1 KiB: 32 steps of a 4-state record ahead, several memory latencies at these step rates.
const PREFETCH_BYTES: usize = 1024;

/// Stops every live lane with `code` at `step`.
#[inline(always)]
fn stop_all<const W: usize>(
    live: &mut [bool; W],
    status: &mut [RolloutStatus; W],
    code: StatusCode,
    step: usize,
) {
    for l in 0..W {
        if live[l] {
            status[l] = RolloutStatus { code, step };
            live[l] = false;
        }
    }
}

/// A group's lane buffers: state `x`, step buffer `next` (`nx` each) and inputs `u` (`nu`).
struct GroupState<'a, const W: usize> {
    x: &'a mut [Lanes<W>],
    next: &'a mut [Lanes<W>],
    u: &'a mut [Lanes<W>],
}

/// Runs one group of up to `W` rollouts (`slots`), the initial states already in `st.x`.
#[inline(always)]
fn run_group<const W: usize>(
    kernel: &mut impl LaneStep<W>,
    law: &mut impl LaneLaw<W>,
    cfg: &RolloutConfig,
    st: GroupState<'_, W>,
    slots: &mut [RolloutSlot<'_>],
    cancel: &AtomicBool,
) {
    let GroupState { x, next, u } = st;
    let (nx, nu) = (x.len(), u.len());
    let used = slots.len();
    let h = Lanes::splat(cfg.dt);
    u.fill(Lanes::splat(0.0));
    let mut status = [RolloutStatus::OK; W];
    // Lanes past `used` are padding (copies of the last rollout): they run like the others but
    // are never recorded or reported.
    let mut live = [true; W];
    let bound = Lanes::splat(cfg.state_bound);
    let every = cfg.record_every;

    let mut step = 0;
    let mut k = 0;
    while step < cfg.steps && live[..used].iter().any(|&a| a) {
        if cancel.load(Ordering::Relaxed) {
            stop_all(&mut live, &mut status, StatusCode::Cancelled, step);
            break;
        }
        law.control(k, step as f64 * cfg.dt, &live, x, u);
        let mut u_finite = Mask::splat(true);
        for v in u.iter() {
            u_finite = u_finite & v.is_finite();
        }
        if !u_finite.all() {
            for l in 0..W {
                if live[l] && !u_finite.test(l) {
                    status[l] = RolloutStatus {
                        code: StatusCode::NonFinite,
                        step,
                    };
                    live[l] = false;
                }
            }
        }
        let to = (step + cfg.control_every).min(cfg.steps);
        let mut all_live = live.iter().all(|&a| a);
        for s in step..to {
            // Polled every step (a relaxed load), so a long control period stops at once.
            if cancel.load(Ordering::Relaxed) {
                stop_all(&mut live, &mut status, StatusCode::Cancelled, s);
                break;
            }
            if every != 0 && s % every == 0 {
                write_record(slots, &live, x, u, s / every);
            }
            if let Some(codes) = step_checked(kernel, x, next, u, h, bound, &mut live, all_live) {
                for l in 0..W {
                    if codes[l] != StatusCode::Ok {
                        status[l] = RolloutStatus {
                            code: codes[l],
                            step: s + 1,
                        };
                    }
                }
                all_live = live.iter().all(|&a| a);
            }
            if !live[..used].iter().any(|&a| a) {
                break;
            }
        }
        step = to;
        k += 1;
    }
    if every != 0 && cfg.steps.is_multiple_of(every) {
        write_record(slots, &live, x, u, cfg.steps / every);
    }
    for (l, slot) in slots.iter_mut().enumerate() {
        // A cancelled batch is discarded by its caller: no NaN fill of its tail.
        if status[l].code != StatusCode::Ok && status[l].code != StatusCode::Cancelled {
            let j = first_unwritten_record(cfg, status[l].step);
            poison_records(slot.x, nx, j);
            poison_records(slot.u, nu, j);
        }
        for (i, dst) in slot.x_final.iter_mut().enumerate() {
            *dst = x[i].0[l];
        }
        *slot.status = status[l];
    }
}

/// One group of rollouts as a [`Kernel`]: loads the per-lane models and states at the
/// kernel's width and runs [`run_group`].
struct Group<'a, 's, 'c, M, C: LaneController + 'c> {
    models: &'a [&'a M],
    ctrl: &'c C,
    /// The controller's per-worker state.
    worker: &'a mut C::Worker<'c>,
    x0: &'a [f64],
    cfg: &'a RolloutConfig,
    first: usize,
    slots: &'a mut [RolloutSlot<'s>],
    cancel: &'a AtomicBool,
    /// The worker's scratch, `W (2 nx + nu + controller and model scratch_lanes)` doubles.
    scratch: &'a mut [f64],
}

impl<'c, M: LanePath, C: LaneController + 'c> Kernel for Group<'_, '_, 'c, M, C> {
    type Output = ();
    #[inline(always)]
    fn run<const W: usize>(self) {
        let (first, len) = (self.first, self.slots.len());
        let index = |l: usize| (first + l).min(first + len - 1);
        let one = self.models.len() == 1;
        let models: [&M; W] = std::array::from_fn(|l| self.models[if one { 0 } else { index(l) }]);
        let (nx, nu) = (models[0].nx(), self.ctrl.nu());
        let mut rest = Lanes::<W>::view_mut(self.scratch);
        let [x, next, u, law_scratch] =
            take_buffers(&mut rest, [nx, nx, nu, self.ctrl.scratch_lanes()]);
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = Lanes::new(std::array::from_fn(|l| self.x0[index(l) * nx + i]));
        }
        let mut kernel = M::load(&models, rest);
        let rollouts = std::array::from_fn(|l| self.cfg.first_rollout + index(l));
        let mut law = self.ctrl.load::<W>(rollouts, x, law_scratch, self.worker);
        let st = GroupState { x, next, u };
        run_group::<W>(&mut kernel, &mut law, self.cfg, st, self.slots, self.cancel)
    }
}

/// Runs the whole batch in lane groups of the level's width (rayon over groups).
#[allow(clippy::too_many_arguments)]
pub(super) fn run<M: LanePath, C: LaneController>(
    models: &[&M],
    ctrl: &C,
    x0: &[f64],
    cfg: &RolloutConfig,
    outputs: &OutputSet,
    slots: &mut [RolloutSlot<'_>],
    min_groups_per_task: usize,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) {
    let level = models[0].lane_level();
    let w = level.width();
    let scratch_len =
        w * (2 * models[0].nx() + ctrl.nu() + ctrl.scratch_lanes() + models[0].scratch_lanes());
    slots
        .par_chunks_mut(w)
        .enumerate()
        .with_min_len(min_groups_per_task)
        .for_each_init(
            || {
                (
                    simd::LaneBuffer::zeroed(scratch_len),
                    models[0].make_data::<f64>(),
                    vec![0.0; outputs.scratch_len()],
                    ctrl.worker(w),
                )
            },
            |(scratch, out_data, out_scratch, worker), (g, group)| {
                let first = g * w;
                let kernel = Group {
                    models,
                    ctrl,
                    worker,
                    x0,
                    cfg,
                    first,
                    slots: group,
                    cancel,
                    scratch: scratch.as_mut_slice(),
                };
                simd::dispatch(level, kernel);
                // Outputs from the recorded states, by the scalar model code (as the scalar path).
                for (l, slot) in group.iter_mut().enumerate() {
                    let model = models[if models.len() == 1 { 0 } else { first + l }];
                    slot.record_outputs(outputs, model, out_data, out_scratch, cfg);
                }
                progress.fetch_add(group.len(), Ordering::Relaxed);
            },
        );
}
