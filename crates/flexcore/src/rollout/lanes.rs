//! The SIMD batch path: the closed-form two-link arm under plain state feedback with RK4,
//! `W` rollouts at a time in [`Lanes<W>`] (4 on baseline x86-64 and AVX2, 8 on AVX-512), the
//! kernel chosen at run time by [`simd::level`](crate::simd::level).
//!
//! This is the benchmark case of the field (an Acrobot balanced by LQR) and the one where the
//! scalar engine is bound by two `sin_cos` per right-hand side. Here one vector `sin_cos` serves
//! `W` rollouts. The lanes reproduce the scalar path operation for operation (the same
//! formulas in the same order, the same `sin_cos`: [`Real::sin_cos_fast`] evaluates the lane
//! `sin_cos` on one lane; the same angle wrapping and clamping), so a rollout gives the same
//! bits whichever path, width or CPU level runs it; the tests in `tests/lanes.rs` check this
//! bit for bit against [`run_one`](super::run_one) at every level the CPU has.
//!
//! Rollouts are grouped by index (`W g .. W g + W - 1`), never by thread, so results do not
//! depend on the thread count. A short last group is padded with copies of its last rollout,
//! whose results are discarded. A lane that fails stops (its state is frozen at the last good
//! value, later records are NaN) while the others go on, exactly as in the scalar path. The
//! common case (every lane live and fine) is decided with vector masks; the per-lane
//! bookkeeping runs only when some lane fails.
//!
//! [`Real::sin_cos_fast`]: crate::scalar::Real::sin_cos_fast

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::outputs::OutputSet;
use super::{
    first_unwritten_record, poison_records, RolloutConfig, RolloutSlot, RolloutStatus, StatusCode,
};
use crate::control::StateFeedback;
use crate::integrate::{tableau::RK4, IntegratorKind};
use crate::model::two_link::{TwoLinkArm, TwoLinkConstants};
use crate::model::Mechanism;
use crate::simd::{self, Kernel, Lanes, Mask};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Whether the lane path serves this batch: two-link models with one actuation pattern,
/// a plain state feedback, RK4.
pub(super) fn applies(
    models: &[&TwoLinkArm],
    controller: &StateFeedback,
    cfg: &RolloutConfig,
) -> bool {
    let pattern = models[0].constants().input_of_joint;
    cfg.integrator == IntegratorKind::Rk4
        && controller.nx == 4
        && controller.nu <= 2
        && models
            .iter()
            .all(|m| m.constants().input_of_joint == pattern)
}

/// Rollouts per lane group at the level in use (the grouping the batch is split by).
pub(super) fn width() -> usize {
    simd::level().width()
}

/// Per-lane model constants as vectors.
#[derive(Clone, Copy)]
pub(super) struct LaneModel<const W: usize> {
    a1: Lanes<W>,
    a2: Lanes<W>,
    a3: Lanes<W>,
    neg_g1: Lanes<W>,
    neg_g2: Lanes<W>,
    b1: Lanes<W>,
    b2: Lanes<W>,
    gx: Lanes<W>,
    gy: Lanes<W>,
    input_of_joint: [Option<usize>; 2],
}

/// Per-lane outcomes of a derivative evaluation.
const OK: u8 = 0;
const NON_FINITE: u8 = 1;
const NOT_SPD: u8 = 2;

#[inline(always)]
fn gather<const W: usize>(
    c: &[TwoLinkConstants; W],
    f: impl Fn(&TwoLinkConstants) -> f64,
) -> Lanes<W> {
    Lanes::new(std::array::from_fn(|l| f(&c[l])))
}

/// Vector masks of a mass-matrix test: `finite` (`det` and `m11` finite) and `spd`
/// (`det > 0 && m11 > 0`).
#[derive(Clone, Copy)]
struct MassTest<const W: usize> {
    finite: Mask<W>,
    spd: Mask<W>,
}

impl<const W: usize> MassTest<W> {
    #[inline(always)]
    fn fine(self) -> bool {
        (self.finite & self.spd).all()
    }

    /// Per lane `OK`, `NON_FINITE` (stage state overflowed) or `NOT_SPD`.
    #[inline(always)]
    fn codes(self) -> [u8; W] {
        std::array::from_fn(|l| {
            if !self.finite.test(l) {
                NON_FINITE
            } else if !self.spd.test(l) {
                NOT_SPD
            } else {
                OK
            }
        })
    }
}

impl<const W: usize> LaneModel<W> {
    #[inline(always)]
    pub(super) fn new(c: &[TwoLinkConstants; W]) -> Self {
        Self {
            a1: gather(c, |k| k.a1),
            a2: gather(c, |k| k.a2),
            a3: gather(c, |k| k.a3),
            // The scalar code computes `-T::c(g) * (...)`: negate the constant, then multiply.
            neg_g1: gather(c, |k| -k.g1),
            neg_g2: gather(c, |k| -k.g2),
            b1: gather(c, |k| k.b1),
            b2: gather(c, |k| k.b2),
            gx: gather(c, |k| k.gx),
            gy: gather(c, |k| k.gy),
            input_of_joint: c[0].input_of_joint,
        }
    }

    /// `xdot = f(x, u)`; mirrors `TwoLinkArm::forward_dynamics`, and returns its mass matrix
    /// test (`!(det > 0 && m11 > 0)` fails; non-finite `det` or `m11` is an overflow).
    #[inline(always)]
    fn derivative(
        &self,
        x: &[Lanes<W>; 4],
        u: &[Lanes<W>; 2],
        xdot: &mut [Lanes<W>; 4],
    ) -> MassTest<W> {
        let (s1, c1) = x[0].sin_cos();
        let (s2, c2) = x[1].sin_cos();
        let s12 = s1 * c2 + c1 * s2;
        let c12 = c1 * c2 - s1 * s2;
        let a2c = self.a2 * c2;
        let m11 = self.a1 + a2c + a2c;
        let m12 = self.a3 + a2c;
        let m22 = self.a3;
        let (w1, w2) = (x[2], x[3]);
        let a2s = self.a2 * s2;
        let grav12 = self.neg_g2 * (self.gx * c12 + self.gy * s12);
        let grav1 = self.neg_g1 * (self.gx * c1 + self.gy * s1) + grav12;
        let h1 = -a2s * (w2 * (w1 + w1 + w2)) + grav1 + self.b1 * w1;
        let h2 = a2s * w1 * w1 + grav12 + self.b2 * w2;
        let zero = Lanes::splat(0.0);
        let tau1 = self.input_of_joint[0].map_or(zero, |k| u[k]);
        let tau2 = self.input_of_joint[1].map_or(zero, |k| u[k]);
        let (r1, r2) = (tau1 - h1, tau2 - h2);
        let det = m11 * m22 - m12 * m12;
        let inv_det = Lanes::splat(1.0) / det;
        xdot[0] = w1;
        xdot[1] = w2;
        xdot[2] = (m22 * r1 - m12 * r2) * inv_det;
        xdot[3] = (m11 * r2 - m12 * r1) * inv_det;
        MassTest {
            finite: det.is_finite() & m11.is_finite(),
            spd: det.simd_gt(zero) & m11.simd_gt(zero),
        }
    }

    /// One RK4 step in place; mirrors `integrate::explicit::step` with the RK4 tableau.
    /// Returns per lane `OK` or the failure of the first failing stage.
    #[inline(always)]
    fn rk4(&self, x: &mut [Lanes<W>; 4], u: &[Lanes<W>; 2], h: Lanes<W>) -> Option<[u8; W]> {
        let mut k = [[Lanes::splat(0.0); 4]; 4];
        let mut bad: Option<[u8; W]> = None;
        for s in 0..4 {
            let mut stage = [Lanes::splat(0.0); 4];
            for i in 0..4 {
                let mut acc = Lanes::splat(0.0);
                for j in 0..s {
                    let a = RK4.a[s][j];
                    if a != 0.0 {
                        acc += Lanes::splat(a) * k[j][i];
                    }
                }
                stage[i] = x[i] + h * acc;
            }
            let mut out = [Lanes::splat(0.0); 4];
            let test = self.derivative(&stage, u, &mut out);
            k[s] = out;
            if !test.fine() {
                // The first failing stage decides, as in the scalar integrator.
                let codes = test.codes();
                let b = bad.get_or_insert([OK; W]);
                for l in 0..W {
                    if b[l] == OK {
                        b[l] = codes[l];
                    }
                }
            }
        }
        for i in 0..4 {
            let mut acc = Lanes::splat(0.0);
            for (s, ks) in k.iter().enumerate() {
                let b = RK4.b[s];
                if b != 0.0 {
                    acc += Lanes::splat(b) * ks[i];
                }
            }
            x[i] += h * acc;
        }
        bad
    }
}

impl<const W: usize> LaneModel<W> {
    /// One RK4 interval of the live lanes of `x` under `u`, with the scalar path's checks
    /// (`advance_interval`): `None` when every lane was live and is fine (the common case,
    /// decided with vector masks; `all_live` says whether every lane is live). Else the new
    /// status code per lane (`Ok` for lanes that go on or were already stopped): a lane that
    /// fails is cleared in `live` and keeps its last good state; live lanes advance.
    #[inline(always)]
    pub(super) fn step_checked(
        &self,
        x: &mut [Lanes<W>; 4],
        u: &[Lanes<W>; 2],
        h: Lanes<W>,
        bound: Lanes<W>,
        live: &mut [bool; W],
        all_live: bool,
    ) -> Option<[StatusCode; W]> {
        let mut next = *x;
        let model_failed = self.rk4(&mut next, u, h);
        if all_live && model_failed.is_none() {
            let mut fine = Mask::splat(true);
            for v in next.iter() {
                fine = fine & v.is_finite() & v.abs().simd_le(bound);
            }
            if fine.all() {
                *x = next;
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
        for i in 0..4 {
            x[i] = keep.select(next[i], x[i]);
        }
        Some(codes)
    }
}

/// `u = clamp(u_ff - K (x - x_ref))` lane by lane; mirrors `StateFeedback::evaluate`.
#[inline(always)]
fn feedback<const W: usize>(ctrl: &StateFeedback, x: &[Lanes<W>; 4], u: &mut [Lanes<W>; 2]) {
    for r in 0..ctrl.nu {
        let row = &ctrl.gain[r * 4..(r + 1) * 4];
        let mut acc = Lanes::splat(ctrl.u_ff[r]);
        for i in 0..4 {
            let mut e = x[i] - Lanes::splat(ctrl.x_ref[i]);
            if ctrl.wrap[i] {
                e = e.wrap_angle();
            }
            acc -= Lanes::splat(row[i]) * e;
        }
        u[r] = acc.clamp(ctrl.u_min[r], ctrl.u_max[r]);
    }
}

/// Writes record `j` (`x` and the first `nu` inputs) of every live lane into its rollout's row.
#[inline(always)]
fn write_record<const W: usize>(
    slots: &mut [RolloutSlot<'_>],
    live: &[bool; W],
    x: &[Lanes<W>; 4],
    u: &[Lanes<W>; 2],
    nu: usize,
    j: usize,
) {
    for (l, slot) in slots.iter_mut().enumerate() {
        if live[l] {
            let row = &mut slot.x[j * 4..(j + 1) * 4];
            for i in 0..4 {
                row[i] = x[i].0[l];
            }
            let row = &mut slot.u[j * nu..(j + 1) * nu];
            for (r, dst) in row.iter_mut().enumerate() {
                *dst = u[r].0[l];
            }
        }
    }
}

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

/// Runs one group of up to `W` rollouts (`slots`, with their models and initial states).
#[inline(always)]
fn run_group<const W: usize>(
    models: &[&TwoLinkArm; W],
    ctrl: &StateFeedback,
    cfg: &RolloutConfig,
    x0: &[&[f64]; W],
    slots: &mut [RolloutSlot<'_>],
    cancel: &AtomicBool,
) {
    let nu = ctrl.nu;
    let used = slots.len();
    let model = LaneModel::<W>::new(&models.map(|m| m.constants()));
    let h = Lanes::splat(cfg.dt);
    let x_init: [Lanes<W>; 4] = std::array::from_fn(|i| Lanes::new(x0.map(|r| r[i])));
    let mut x = x_init;
    let mut u = [Lanes::splat(0.0); 2];
    let mut status = [RolloutStatus::OK; W];
    // Lanes past `used` are padding (copies of the last rollout): they run like the others but
    // are never recorded or reported.
    let mut live = [true; W];
    let bound = Lanes::splat(cfg.state_bound);
    let every = cfg.record_every;

    let mut step = 0;
    while step < cfg.steps && live[..used].iter().any(|&a| a) {
        if cancel.load(Ordering::Relaxed) {
            stop_all(&mut live, &mut status, StatusCode::Cancelled, step);
            break;
        }
        feedback(ctrl, &x, &mut u);
        let mut u_finite = Mask::splat(true);
        for r in 0..nu {
            u_finite = u_finite & u[r].is_finite();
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
                write_record(slots, &live, &x, &u, nu, s / every);
            }
            if let Some(codes) = model.step_checked(&mut x, &u, h, bound, &mut live, all_live) {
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
    }
    if every != 0 && cfg.steps % every == 0 {
        write_record(slots, &live, &x, &u, nu, cfg.steps / every);
    }
    for (l, slot) in slots.iter_mut().enumerate() {
        // A cancelled batch is discarded by its caller: no NaN fill of its tail.
        if status[l].code != StatusCode::Ok && status[l].code != StatusCode::Cancelled {
            let j = first_unwritten_record(cfg, status[l].step);
            poison_records(slot.x, 4, j);
            poison_records(slot.u, nu, j);
        }
        for (i, dst) in slot.x_final.iter_mut().enumerate() {
            *dst = x[i].0[l];
        }
        *slot.status = status[l];
    }
}

/// One group of rollouts as a [`Kernel`]: builds the per-lane models and states at the
/// kernel's width and runs [`run_group`].
struct Group<'a, 's> {
    models: &'a [&'a TwoLinkArm],
    ctrl: &'a StateFeedback,
    x0: &'a [f64],
    cfg: &'a RolloutConfig,
    first: usize,
    slots: &'a mut [RolloutSlot<'s>],
    cancel: &'a AtomicBool,
}

impl Kernel for Group<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn run<const W: usize>(self) {
        let (first, len) = (self.first, self.slots.len());
        let index = |l: usize| (first + l).min(first + len - 1);
        let one = self.models.len() == 1;
        let m: [&TwoLinkArm; W] =
            std::array::from_fn(|l| self.models[if one { 0 } else { index(l) }]);
        let s: [&[f64]; W] = std::array::from_fn(|l| &self.x0[index(l) * 4..index(l) * 4 + 4]);
        run_group::<W>(&m, self.ctrl, self.cfg, &s, self.slots, self.cancel)
    }
}

/// Runs the whole batch in lane groups of [`width`] rollouts (rayon over groups).
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    models: &[&TwoLinkArm],
    ctrl: &StateFeedback,
    x0: &[f64],
    cfg: &RolloutConfig,
    outputs: &OutputSet,
    slots: &mut [RolloutSlot<'_>],
    min_groups_per_task: usize,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) {
    let level = simd::level();
    let w = level.width();
    slots
        .par_chunks_mut(w)
        .enumerate()
        .with_min_len(min_groups_per_task)
        .for_each_init(
            || vec![0.0; outputs.scratch_len()],
            |out_scratch, (g, group)| {
                let first = g * w;
                let kernel = Group {
                    models,
                    ctrl,
                    x0,
                    cfg,
                    first,
                    slots: group,
                    cancel,
                };
                simd::dispatch(level, kernel);
                // Outputs from the recorded states, by the scalar model code (as the scalar path).
                for (l, slot) in group.iter_mut().enumerate() {
                    let model = models[if models.len() == 1 { 0 } else { first + l }];
                    outputs.record(
                        model,
                        &mut model.make_data::<f64>(),
                        out_scratch,
                        cfg,
                        *slot.status,
                        slot.x,
                        slot.y,
                    );
                }
                progress.fetch_add(group.len(), Ordering::Relaxed);
            },
        );
}
