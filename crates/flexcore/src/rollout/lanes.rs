//! The SIMD batch path: the closed-form two-link arm under plain state feedback with RK4, four
//! rollouts at a time in `wide::f64x4` lanes.
//!
//! This is the benchmark case of the field (an Acrobot balanced by LQR) and the one where the
//! scalar engine is bound by two `sin_cos` per right-hand side. Here one vector `sin_cos` serves
//! four rollouts. The lanes reproduce the scalar path operation for operation (the same
//! formulas in the same order, the same `sin_cos` algorithm: [`Real::sin_cos_fast`] evaluates
//! `f64x4::sin_cos` on a splat), so a rollout gives the same bits whichever path runs it; the
//! tests in `tests/lanes.rs` check this bit for bit against [`run_one`](super::run_one).
//!
//! Rollouts are grouped by index (`4 g .. 4 g + 3`), never by thread, so results do not depend
//! on the thread count. A short last group is padded with copies of its last rollout, whose
//! results are discarded. A lane that fails stops (its state is frozen at the last good value,
//! later records are NaN) while the others go on, exactly as in the scalar path.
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
use crate::scalar::wrap_angle;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use wide::f64x4;

const LANES: usize = 4;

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

/// Per-lane model constants as vectors.
#[derive(Clone, Copy)]
struct LaneModel {
    a1: f64x4,
    a2: f64x4,
    a3: f64x4,
    neg_g1: f64x4,
    neg_g2: f64x4,
    b1: f64x4,
    b2: f64x4,
    gx: f64x4,
    gy: f64x4,
    input_of_joint: [Option<usize>; 2],
}

/// Per-lane outcomes of a derivative evaluation.
const OK: u8 = 0;
const NON_FINITE: u8 = 1;
const NOT_SPD: u8 = 2;

fn gather(c: &[TwoLinkConstants; LANES], f: impl Fn(&TwoLinkConstants) -> f64) -> f64x4 {
    f64x4::new([f(&c[0]), f(&c[1]), f(&c[2]), f(&c[3])])
}

impl LaneModel {
    fn new(c: &[TwoLinkConstants; LANES]) -> Self {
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

    /// `xdot = f(x, u)`; mirrors `TwoLinkArm::forward_dynamics`. Returns per lane `OK`, or the
    /// failure of its mass matrix test: `NON_FINITE` if `det` or `m11` is not finite (the stage state
    /// overflowed), else `NOT_SPD` when `!(det > 0 && m11 > 0)`.
    #[inline(always)]
    fn derivative(&self, x: &[f64x4; 4], u: &[f64x4; 2], xdot: &mut [f64x4; 4]) -> [u8; LANES] {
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
        let zero = f64x4::splat(0.0);
        let tau1 = self.input_of_joint[0].map_or(zero, |k| u[k]);
        let tau2 = self.input_of_joint[1].map_or(zero, |k| u[k]);
        let (r1, r2) = (tau1 - h1, tau2 - h2);
        let det = m11 * m22 - m12 * m12;
        let inv_det = f64x4::splat(1.0) / det;
        xdot[0] = w1;
        xdot[1] = w2;
        xdot[2] = (m22 * r1 - m12 * r2) * inv_det;
        xdot[3] = (m11 * r2 - m12 * r1) * inv_det;
        let (det, m11) = (det.to_array(), m11.to_array());
        let mut bad = [OK; LANES];
        for l in 0..LANES {
            if !(det[l].is_finite() && m11[l].is_finite()) {
                bad[l] = NON_FINITE;
            } else if !(det[l] > 0.0 && m11[l] > 0.0) {
                bad[l] = NOT_SPD;
            }
        }
        bad
    }

    /// One RK4 step in place; mirrors `integrate::explicit::step` with the RK4 tableau.
    #[inline(always)]
    fn rk4(&self, x: &mut [f64x4; 4], u: &[f64x4; 2], h: f64x4) -> [u8; LANES] {
        let mut k = [[f64x4::splat(0.0); 4]; 4];
        let mut bad = [OK; LANES];
        for s in 0..4 {
            let mut stage = [f64x4::splat(0.0); 4];
            for i in 0..4 {
                let mut acc = f64x4::splat(0.0);
                for j in 0..s {
                    let a = RK4.a[s][j];
                    if a != 0.0 {
                        acc += f64x4::splat(a) * k[j][i];
                    }
                }
                stage[i] = x[i] + h * acc;
            }
            let mut out = [f64x4::splat(0.0); 4];
            let failed = self.derivative(&stage, u, &mut out);
            k[s] = out;
            // The first failing stage decides, as in the scalar integrator.
            for l in 0..LANES {
                if bad[l] == OK {
                    bad[l] = failed[l];
                }
            }
        }
        for i in 0..4 {
            let mut acc = f64x4::splat(0.0);
            for (s, ks) in k.iter().enumerate() {
                let b = RK4.b[s];
                if b != 0.0 {
                    acc += f64x4::splat(b) * ks[i];
                }
            }
            x[i] += h * acc;
        }
        bad
    }
}

/// `u = clamp(u_ff - K (x - x_ref))` lane by lane; mirrors `StateFeedback::evaluate`.
#[inline(always)]
fn feedback(ctrl: &StateFeedback, x: &[f64x4; 4], u: &mut [f64x4; 2]) {
    for r in 0..ctrl.nu {
        let row = &ctrl.gain[r * 4..(r + 1) * 4];
        let mut acc = f64x4::splat(ctrl.u_ff[r]);
        for i in 0..4 {
            let mut e = x[i] - f64x4::splat(ctrl.x_ref[i]);
            if ctrl.wrap[i] {
                e = f64x4::new(e.to_array().map(wrap_angle));
            }
            acc -= f64x4::splat(row[i]) * e;
        }
        // f64::clamp per lane: NaN stays NaN, as in the scalar path.
        let (lo, hi) = (ctrl.u_min[r], ctrl.u_max[r]);
        u[r] = f64x4::new(acc.to_array().map(|v| v.clamp(lo, hi)));
    }
}

fn lane(v: &[f64x4], l: usize) -> impl Iterator<Item = f64> + '_ {
    v.iter().map(move |x| x.as_array()[l])
}

/// Runs one group of up to four rollouts (`slots`, with their models and initial states).
#[allow(clippy::too_many_arguments)]
fn run_group(
    models: [&TwoLinkArm; LANES],
    ctrl: &StateFeedback,
    cfg: &RolloutConfig,
    x0: [&[f64]; LANES],
    slots: &mut [RolloutSlot<'_>],
    cancel: &AtomicBool,
) {
    let nu = ctrl.nu;
    let used = slots.len();
    let model = LaneModel::new(&models.map(|m| m.constants()));
    let h = f64x4::splat(cfg.dt);
    let mut x = [f64x4::splat(0.0); 4];
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = f64x4::new([x0[0][i], x0[1][i], x0[2][i], x0[3][i]]);
    }
    let mut u = [f64x4::splat(0.0); 2];
    let mut status = [RolloutStatus::OK; LANES];
    // Lanes past `used` are padding (copies of the last rollout): they run like the others but
    // are never recorded or reported.
    let mut live = [true; LANES];
    let bound = f64x4::splat(cfg.state_bound);
    let record = |slots: &mut [RolloutSlot<'_>],
                  live: &[bool; LANES],
                  x: &[f64x4; 4],
                  u: &[f64x4; 2],
                  step: usize| {
        if cfg.record_every != 0 && step % cfg.record_every == 0 {
            let j = step / cfg.record_every;
            for (l, slot) in slots.iter_mut().enumerate() {
                if live[l] {
                    for (dst, v) in slot.x[j * 4..(j + 1) * 4].iter_mut().zip(lane(x, l)) {
                        *dst = v;
                    }
                    for (dst, v) in slot.u[j * nu..(j + 1) * nu]
                        .iter_mut()
                        .zip(lane(&u[..nu], l))
                    {
                        *dst = v;
                    }
                }
            }
        }
    };

    let mut step = 0;
    while step < cfg.steps && live[..used].iter().any(|&a| a) {
        if cancel.load(Ordering::Relaxed) {
            for l in 0..LANES {
                if live[l] {
                    status[l] = RolloutStatus {
                        code: StatusCode::Cancelled,
                        step,
                    };
                    live[l] = false;
                }
            }
            break;
        }
        feedback(ctrl, &x, &mut u);
        for l in 0..LANES {
            if live[l] && lane(&u[..nu], l).any(|v| !v.is_finite()) {
                status[l] = RolloutStatus {
                    code: StatusCode::NonFinite,
                    step,
                };
                live[l] = false;
            }
        }
        let to = (step + cfg.control_every).min(cfg.steps);
        for s in step..to {
            // Polled every step (a relaxed load), so a long control period stops at once.
            if cancel.load(Ordering::Relaxed) {
                for l in 0..LANES {
                    if live[l] {
                        status[l] = RolloutStatus {
                            code: StatusCode::Cancelled,
                            step: s,
                        };
                        live[l] = false;
                    }
                }
                break;
            }
            record(slots, &live, &x, &u, s);
            let mut next = x;
            let model_failed = model.rk4(&mut next, &u, h);
            // The common case, checked with vector masks: every lane live and fine.
            let all_fine = live.iter().all(|&a| a)
                && model_failed.iter().all(|&b| b == OK)
                && next
                    .iter()
                    .all(|v| (v.is_finite() & v.abs().simd_le(bound)).all());
            if all_fine {
                x = next;
                continue;
            }
            let failed_at = s + 1;
            for l in 0..LANES {
                if !live[l] {
                    continue;
                }
                let code = if model_failed[l] == NON_FINITE {
                    StatusCode::NonFinite
                } else if model_failed[l] == NOT_SPD {
                    StatusCode::ModelError
                } else {
                    let mut code = StatusCode::Ok;
                    for v in lane(&next, l) {
                        if !v.is_finite() {
                            code = StatusCode::NonFinite;
                            break;
                        }
                        if v.abs() > cfg.state_bound {
                            code = StatusCode::Diverged;
                        }
                    }
                    code
                };
                if code != StatusCode::Ok {
                    status[l] = RolloutStatus {
                        code,
                        step: failed_at,
                    };
                    live[l] = false;
                }
            }
            // Failed lanes keep their last good state; live lanes advance.
            for i in 0..4 {
                let (old, new) = (x[i].to_array(), next[i].to_array());
                let mut merged = old;
                for l in 0..LANES {
                    if live[l] {
                        merged[l] = new[l];
                    }
                }
                x[i] = f64x4::new(merged);
            }
            if !live[..used].iter().any(|&a| a) {
                break;
            }
        }
        step = to;
    }
    if cfg.record_every != 0 && cfg.steps % cfg.record_every == 0 {
        record(slots, &live, &x, &u, cfg.steps);
    }
    for (l, slot) in slots.iter_mut().enumerate() {
        // A cancelled batch is discarded by its caller: no NaN fill of its tail.
        if status[l].code != StatusCode::Ok && status[l].code != StatusCode::Cancelled {
            let j = first_unwritten_record(cfg, status[l].step);
            poison_records(slot.x, 4, j);
            poison_records(slot.u, nu, j);
        }
        for (dst, v) in slot.x_final.iter_mut().zip(lane(&x, l)) {
            *dst = v;
        }
        *slot.status = status[l];
    }
}

/// Runs the whole batch in lane groups (rayon over groups).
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
    slots
        .par_chunks_mut(LANES)
        .enumerate()
        .with_min_len(min_groups_per_task)
        .for_each_init(
            || vec![0.0; outputs.scratch_len()],
            |out_scratch, (g, group)| {
                let first = g * LANES;
                let index = |l: usize| (first + l).min(first + group.len() - 1);
                let model_of = |l: usize| models[if models.len() == 1 { 0 } else { index(l) }];
                let state_of = |l: usize| &x0[index(l) * 4..index(l) * 4 + 4];
                let lane_models = [model_of(0), model_of(1), model_of(2), model_of(3)];
                let lane_x0 = [state_of(0), state_of(1), state_of(2), state_of(3)];
                run_group(lane_models, ctrl, cfg, lane_x0, group, cancel);
                // Outputs from the recorded states, by the scalar model code (as the scalar path).
                for (l, slot) in group.iter_mut().enumerate() {
                    let model = lane_models[l];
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
