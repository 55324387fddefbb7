//! The SIMD batch path of the single flexible link: plain state feedback, RK4, four rollouts
//! at a time in SIMD lanes.
//!
//! The lanes run [`FastLink`]'s forward dynamics (the Schur complement on the hub row, the
//! constant modal block solved when the model was built) operation for operation, with the
//! same `sin_cos` algorithm ([`Real::sin_cos_fast`] evaluates the vector `sin_cos` on a splat),
//! and the engine's RK4 step, record, check and failure handling as [`run_one`] does them, so
//! a rollout gives the same bits whichever path runs it (`tests/flexcore/lanes_flexible.rs`
//! checks this against [`run_one`] bit for bit).
//!
//! Rollouts are grouped by index (`4 g .. 4 g + 3`), never by thread, so results do not
//! depend on the thread count. A short last group is padded with copies of its last rollout,
//! whose results are discarded. A lane that fails stops (its state frozen at the last good
//! value, later records NaN) while the others go on, as in the scalar path.
//!
//! Only elementwise arithmetic, `sin_cos`, comparisons, `splat`, `new` and `to_array` of the
//! lane type are used, through the [`Lanes`] alias, so the lane type can be swapped.
//!
//! [`run_one`]: super::run_one
//! [`Real::sin_cos_fast`]: crate::scalar::Real::sin_cos_fast

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::outputs::OutputSet;
use super::{
    first_unwritten_record, poison_records, RolloutConfig, RolloutSlot, RolloutStatus, StatusCode,
};
use crate::control::StateFeedback;
use crate::integrate::{tableau::RK4, IntegratorKind};
use crate::model::flexible_link::FlexibleLink;
use crate::model::flexible_link_fast::FastLink;
use crate::model::Mechanism;
use crate::scalar::wrap_angle;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The lane type: four `f64` rollouts side by side (the same FMA-free arithmetic and `sin_cos`
/// as [`Real::sin_cos_fast`], so the scalar fast path gives the same bits).
type Lanes = crate::simd::Lanes<LANES>;

const LANES: usize = 4;

/// Per-lane outcomes of a derivative evaluation.
const OK: u8 = 0;
const NON_FINITE: u8 = 1;
const NOT_SPD: u8 = 2;

/// Whether the lane path serves this batch: flexible links with the fast path and one mode
/// count, a plain state feedback with one input over the whole state, RK4.
pub(super) fn applies(
    models: &[&FlexibleLink],
    controller: &StateFeedback,
    cfg: &RolloutConfig,
) -> bool {
    let n = models[0].n_modes();
    cfg.integrator == IntegratorKind::Rk4
        && controller.nu == 1
        && controller.nx == 2 * (n + 1)
        && models
            .iter()
            .all(|m| m.n_modes() == n && m.fast_path().is_some())
}

/// [`FastLink`]'s constants of four rollouts, lane by lane.
struct LaneLink {
    n: usize,
    phi: Vec<Lanes>,
    stiffness: Vec<Lanes>,
    m22_inv: Vec<Lanes>,
    w: Vec<Lanes>,
    damping: Vec<Lanes>,
    a: Vec<Lanes>,
    schur_inertia: Lanes,
    grav_first: Lanes,
    hub_friction: Lanes,
    g_down: Lanes,
    g_x: Lanes,
}

fn gather(c: &[&FastLink; LANES], f: impl Fn(&FastLink) -> f64) -> Lanes {
    Lanes::new([f(c[0]), f(c[1]), f(c[2]), f(c[3])])
}

fn gather_into(out: &mut Vec<Lanes>, c: &[&FastLink; LANES], f: impl Fn(&FastLink) -> &[f64]) {
    out.clear();
    let len = f(c[0]).len();
    out.extend((0..len).map(|k| gather(c, |m| f(m)[k])));
}

impl LaneLink {
    fn empty() -> Self {
        let zero = Lanes::splat(0.0);
        Self {
            n: 0,
            phi: Vec::new(),
            stiffness: Vec::new(),
            m22_inv: Vec::new(),
            w: Vec::new(),
            damping: Vec::new(),
            a: Vec::new(),
            schur_inertia: zero,
            grav_first: zero,
            hub_friction: zero,
            g_down: zero,
            g_x: zero,
        }
    }

    /// Loads the constants of four models (same mode count), reusing the buffers.
    fn load(&mut self, c: &[&FastLink; LANES]) {
        self.n = c[0].n;
        gather_into(&mut self.phi, c, |m| &m.phi);
        gather_into(&mut self.stiffness, c, |m| &m.stiffness);
        gather_into(&mut self.m22_inv, c, |m| &m.m22_inv);
        gather_into(&mut self.w, c, |m| &m.schur_coupling);
        gather_into(&mut self.damping, c, |m| &m.damping);
        gather_into(&mut self.a, c, |m| &m.grav_modal);
        self.schur_inertia = gather(c, |m| m.schur_inertia);
        self.grav_first = gather(c, |m| m.grav_first);
        self.hub_friction = gather(c, |m| m.hub_friction);
        self.g_down = gather(c, |m| m.g_down);
        self.g_x = gather(c, |m| m.g_x);
    }

    /// `xdot = f(x, u)` (`x`, `xdot`: `2 (n + 1)`; `r1`: `n` scratch); mirrors
    /// `Mechanism::state_derivative` with [`FastLink::forward_dynamics`]. Returns per lane
    /// `OK` or the failure the scalar kernel reports.
    #[inline(always)]
    fn kernel(
        &self,
        n: usize,
        x: &[Lanes],
        u: Lanes,
        r1: &mut [Lanes],
        xdot: &mut [Lanes],
    ) -> [u8; LANES] {
        let nq = n + 1;
        let (x, xdot) = (&x[..2 * nq], &mut xdot[..2 * nq]);
        let (q, qd) = x.split_at(nq);
        let (qdot_out, qdd) = xdot.split_at_mut(nq);
        qdot_out.copy_from_slice(qd);
        let phi = &self.phi[..n * n];
        let stiffness = &self.stiffness[..n * n];
        let m22_inv = &self.m22_inv[..n * n];
        let w = &self.w[..n];
        let damping = &self.damping[..n];
        let a = &self.a[..n];
        let r1 = &mut r1[..n];
        let (th, delta) = (q[0], &q[1..nq]);
        let (thd, deltad) = (qd[0], &qd[1..nq]);
        let zero = Lanes::splat(0.0);
        let (g, gx) = (self.g_down, self.g_x);
        let (s, c) = th.sin_cos();
        let thd2 = thd * thd;
        let (gs, gxc) = (g * s, gx * c);
        let mut quad = zero;
        let mut coriolis = zero;
        let mut a_delta = zero;
        for i in 0..n {
            let mut phi_delta = zero;
            let mut k_delta = zero;
            for j in 0..n {
                phi_delta += phi[i * n + j] * delta[j];
                k_delta += stiffness[i * n + j] * delta[j];
            }
            quad += delta[i] * phi_delta;
            coriolis += phi_delta * deltad[i];
            a_delta += a[i] * delta[i];
            r1[i] = a[i] * (gxc - gs) + thd2 * phi_delta - (k_delta + damping[i] * deltad[i]);
        }
        let sf = self.grav_first;
        let h0 = Lanes::splat(2.0) * thd * coriolis
            + g * (sf * s + a_delta * c)
            + self.hub_friction * thd
            + gx * (a_delta * s - sf * c);
        let r0 = u - h0;
        let sigma = self.schur_inertia + quad;
        let mut wr = zero;
        for i in 0..n {
            wr += w[i] * r1[i];
        }
        let thdd = (r0 - wr) / sigma;
        qdd[0] = thdd;
        for i in 0..n {
            let mut v = zero;
            for j in 0..n {
                v += m22_inv[i * n + j] * r1[j];
            }
            qdd[i + 1] = v - w[i] * thdd;
        }
        // The scalar kernel's checks, lane by lane, in its order: a non-finite `sigma` or
        // right-hand side, then `sigma <= 0`, then a non-finite solution.
        let mut inputs = sigma.to_array();
        let r0 = r0.to_array();
        let sigma = sigma.to_array();
        for l in 0..LANES {
            inputs[l] = if sigma[l].is_finite() && r0[l].is_finite() {
                0.0
            } else {
                f64::NAN
            };
        }
        let mut bad = [OK; LANES];
        let mut probe = Lanes::new(inputs);
        for i in 0..n {
            // `v * 0` is NaN exactly when `v` is not finite.
            probe += r1[i] * zero;
        }
        let mut out = zero;
        for v in qdd.iter() {
            out += *v * zero;
        }
        let (probe, out) = (probe.to_array(), out.to_array());
        for l in 0..LANES {
            bad[l] = if probe[l].is_nan() {
                NON_FINITE
            } else if sigma[l] <= 0.0 {
                // `sigma` is finite here (the probe above), so this is `!(sigma > 0)`.
                NOT_SPD
            } else if out[l].is_nan() {
                NON_FINITE
            } else {
                OK
            };
        }
        bad
    }

    /// One RK4 step in place (`x`: `nx`); mirrors `integrate::explicit::step` with the RK4
    /// tableau, which stops at the first failing stage: that stage's failure is the lane's.
    /// Returns per lane `OK` or the failure the scalar kernel reports.
    #[inline]
    fn rk4(&self, x: &mut [Lanes], u: Lanes, h: Lanes, w: &mut Stages) -> [u8; LANES] {
        // One instance per mode count up to 8, so that every loop below has a constant length.
        match self.n {
            1 => self.rk4_n(1, x, u, h, w),
            2 => self.rk4_n(2, x, u, h, w),
            3 => self.rk4_n(3, x, u, h, w),
            4 => self.rk4_n(4, x, u, h, w),
            5 => self.rk4_n(5, x, u, h, w),
            6 => self.rk4_n(6, x, u, h, w),
            7 => self.rk4_n(7, x, u, h, w),
            8 => self.rk4_n(8, x, u, h, w),
            n => self.rk4_n(n, x, u, h, w),
        }
    }

    #[inline(always)]
    fn rk4_n(&self, n: usize, x: &mut [Lanes], u: Lanes, h: Lanes, w: &mut Stages) -> [u8; LANES] {
        let nx = 2 * (n + 1);
        let x = &mut x[..nx];
        let stages = &mut w.stages[..4 * nx];
        let stage = &mut w.stage[..nx];
        let zero = Lanes::splat(0.0);
        let mut bad = [OK; LANES];
        for s in 0..4 {
            let (done, rest) = stages.split_at_mut(s * nx);
            for i in 0..nx {
                let mut acc = zero;
                for j in 0..s {
                    let a = RK4.a[s][j];
                    if a != 0.0 {
                        acc += Lanes::splat(a) * done[j * nx + i];
                    }
                }
                stage[i] = x[i] + h * acc;
            }
            // `xdot = f(x, u)`, as `Mechanism::state_derivative` with `FastLink`.
            let failed = self.kernel(n, stage, u, &mut w.r1, &mut rest[..nx]);
            for l in 0..LANES {
                if bad[l] == OK {
                    bad[l] = failed[l];
                }
            }
        }
        for i in 0..nx {
            let mut acc = zero;
            for s in 0..4 {
                let b = RK4.b[s];
                if b != 0.0 {
                    acc += Lanes::splat(b) * stages[s * nx + i];
                }
            }
            x[i] += h * acc;
        }
        bad
    }
}

/// The RK4 step's buffers: stage derivatives `4 nx`, stage state `nx`, kernel scratch `n`.
struct Stages {
    stages: Vec<Lanes>,
    stage: Vec<Lanes>,
    r1: Vec<Lanes>,
}

/// A worker's buffers, made once per worker.
struct Work {
    link: LaneLink,
    x: Vec<Lanes>,
    next: Vec<Lanes>,
    rk: Stages,
    out_scratch: Vec<f64>,
}

impl Work {
    fn new(nx: usize, out_scratch: usize) -> Self {
        let zero = Lanes::splat(0.0);
        Self {
            link: LaneLink::empty(),
            x: vec![zero; nx],
            next: vec![zero; nx],
            rk: Stages {
                stages: vec![zero; 4 * nx],
                stage: vec![zero; nx],
                r1: vec![zero; nx],
            },
            out_scratch: vec![0.0; out_scratch],
        }
    }
}

/// `u = clamp(u_ff - K (x - x_ref))` lane by lane, one input; mirrors `StateFeedback::evaluate`.
#[inline(always)]
fn feedback(ctrl: &StateFeedback, x: &[Lanes]) -> Lanes {
    let mut acc = Lanes::splat(ctrl.u_ff[0]);
    for i in 0..ctrl.nx {
        let mut e = x[i] - Lanes::splat(ctrl.x_ref[i]);
        if ctrl.wrap[i] {
            e = Lanes::new(e.to_array().map(wrap_angle));
        }
        acc -= Lanes::splat(ctrl.gain[i]) * e;
    }
    // f64::clamp per lane: NaN stays NaN, as in the scalar path.
    let (lo, hi) = (ctrl.u_min[0], ctrl.u_max[0]);
    Lanes::new(acc.to_array().map(|v| v.clamp(lo, hi)))
}

fn lane(v: &[Lanes], l: usize) -> impl Iterator<Item = f64> + '_ {
    v.iter().map(move |x| x.to_array()[l])
}

/// Writes record `j` of every live lane (`x`: `nx` lanes, `u`: one input).
fn record(slots: &mut [RolloutSlot<'_>], live: &[bool; LANES], x: &[Lanes], u: Lanes, j: usize) {
    let nx = x.len();
    let u = u.to_array();
    for (l, slot) in slots.iter_mut().enumerate() {
        if live[l] {
            for (dst, v) in slot.x[j * nx..(j + 1) * nx].iter_mut().zip(lane(x, l)) {
                *dst = v;
            }
            slot.u[j] = u[l];
        }
    }
}

/// Runs one group of up to four rollouts (`slots`), the models already loaded into `w.link`
/// and the initial states into `w.x`.
fn run_group(
    ctrl: &StateFeedback,
    cfg: &RolloutConfig,
    slots: &mut [RolloutSlot<'_>],
    w: &mut Work,
    cancel: &AtomicBool,
) {
    let nx = w.x.len();
    let used = slots.len();
    let h = Lanes::splat(cfg.dt);
    let mut u = Lanes::splat(0.0);
    let mut status = [RolloutStatus::OK; LANES];
    // Lanes past `used` are padding (copies of the last rollout): they run like the others but
    // are never recorded or reported.
    let mut live = [true; LANES];
    let stop_all = |status: &mut [RolloutStatus; LANES], live: &mut [bool; LANES], step| {
        for l in 0..LANES {
            if live[l] {
                status[l] = RolloutStatus {
                    code: StatusCode::Cancelled,
                    step,
                };
                live[l] = false;
            }
        }
    };
    let mut step = 0;
    while step < cfg.steps && live[..used].iter().any(|&a| a) {
        if cancel.load(Ordering::Relaxed) {
            stop_all(&mut status, &mut live, step);
            break;
        }
        u = feedback(ctrl, &w.x);
        let ua = u.to_array();
        for l in 0..LANES {
            if live[l] && !ua[l].is_finite() {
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
                stop_all(&mut status, &mut live, s);
                break;
            }
            if cfg.record_every != 0 && s % cfg.record_every == 0 {
                record(slots, &live, &w.x, u, s / cfg.record_every);
            }
            let next = &mut w.next;
            next.copy_from_slice(&w.x);
            let model_failed = w.link.rk4(next, u, h, &mut w.rk);
            let all_fine = live.iter().all(|&a| a) && model_failed.iter().all(|&b| b == OK) && {
                // Finite and within the bound in every lane: `|v| <= bound` is false for NaN.
                let mut fine = true;
                for v in next.iter() {
                    for e in v.to_array() {
                        fine &= e.abs() <= cfg.state_bound && e.is_finite();
                    }
                }
                fine
            };
            if all_fine {
                std::mem::swap(&mut w.x, &mut w.next);
                continue;
            }
            let failed_at = s + 1;
            for l in 0..LANES {
                if !live[l] {
                    continue;
                }
                let code = match model_failed[l] {
                    NON_FINITE => StatusCode::NonFinite,
                    NOT_SPD => StatusCode::ModelError,
                    _ => {
                        let mut code = StatusCode::Ok;
                        for v in lane(&w.next, l) {
                            if !v.is_finite() {
                                code = StatusCode::NonFinite;
                                break;
                            }
                            if v.abs() > cfg.state_bound {
                                code = StatusCode::Diverged;
                            }
                        }
                        code
                    }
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
            for i in 0..nx {
                let (old, new) = (w.x[i].to_array(), w.next[i].to_array());
                let mut merged = old;
                for l in 0..LANES {
                    if live[l] {
                        merged[l] = new[l];
                    }
                }
                w.x[i] = Lanes::new(merged);
            }
            if !live[..used].iter().any(|&a| a) {
                break;
            }
        }
        step = to;
    }
    if cfg.record_every != 0 && cfg.steps % cfg.record_every == 0 {
        record(slots, &live, &w.x, u, cfg.steps / cfg.record_every);
    }
    for (l, slot) in slots.iter_mut().enumerate() {
        // A cancelled batch is discarded by its caller: no NaN fill of its tail.
        if status[l].code != StatusCode::Ok && status[l].code != StatusCode::Cancelled {
            let j = first_unwritten_record(cfg, status[l].step);
            poison_records(slot.x, nx, j);
            poison_records(slot.u, 1, j);
        }
        for (dst, v) in slot.x_final.iter_mut().zip(lane(&w.x, l)) {
            *dst = v;
        }
        *slot.status = status[l];
    }
}

/// Runs the whole batch in lane groups (rayon over groups).
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    models: &[&FlexibleLink],
    ctrl: &StateFeedback,
    x0: &[f64],
    cfg: &RolloutConfig,
    outputs: &OutputSet,
    slots: &mut [RolloutSlot<'_>],
    min_groups_per_task: usize,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) {
    let nx = models[0].nx();
    slots
        .par_chunks_mut(LANES)
        .enumerate()
        .with_min_len(min_groups_per_task)
        .for_each_init(
            || {
                (
                    Work::new(nx, outputs.scratch_len()),
                    models[0].make_data::<f64>(),
                )
            },
            |(w, out_data), (g, group)| {
                let first = g * LANES;
                let index = |l: usize| (first + l).min(first + group.len() - 1);
                let model_of = |l: usize| models[if models.len() == 1 { 0 } else { index(l) }];
                let lane_models = [model_of(0), model_of(1), model_of(2), model_of(3)];
                let fast = lane_models.map(|m| m.fast_path().expect("checked by `applies`"));
                w.link.load(&fast);
                for i in 0..nx {
                    w.x[i] = Lanes::new([0, 1, 2, 3].map(|l| x0[index(l) * nx + i]));
                }
                run_group(ctrl, cfg, group, w, cancel);
                // Outputs from the recorded states, by the scalar model code (as the scalar path).
                for (l, slot) in group.iter_mut().enumerate() {
                    outputs.record(
                        lane_models[l],
                        out_data,
                        &mut w.out_scratch,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{BoundaryCondition, UniformBeam};
    use crate::model::flexible_link::FlexibleLinkParams;

    /// The batches of `tests/flexcore/lanes_flexible.rs` take this path (there the results
    /// are compared with the scalar engine; here, that the comparison is with the lanes).
    #[test]
    fn the_lane_path_serves_flexible_links_under_state_feedback_with_rk4() {
        let md = |n| {
            UniformBeam::new(1.0, 1.0, 10.0)
                .unwrap()
                .modal_data(n, BoundaryCondition::ClampedFree, 0.01)
                .unwrap()
        };
        let p = FlexibleLinkParams {
            hub_inertia: 0.1,
            ..Default::default()
        };
        let (three, eight) = (
            FlexibleLink::new(md(3), p).unwrap(),
            FlexibleLink::new(md(8), p).unwrap(),
        );
        let inf = f64::INFINITY;
        let ctrl = |nx: usize, nu: usize| {
            StateFeedback::new(
                nx,
                nu,
                vec![1.0; nx * nu],
                vec![0.0; nx],
                vec![0.0; nu],
                vec![-inf; nu],
                vec![inf; nu],
                vec![false; nx],
            )
            .unwrap()
        };
        let rk4 = RolloutConfig::new(0.001, 10, IntegratorKind::Rk4);
        assert!(applies(&[&three], &ctrl(8, 1), &rk4));
        assert!(applies(&[&eight, &eight], &ctrl(18, 1), &rk4));
        // Mixed mode counts, another integrator, or a controller of another size do not.
        assert!(!applies(&[&three, &eight], &ctrl(8, 1), &rk4));
        let euler = RolloutConfig::new(0.001, 10, IntegratorKind::Euler);
        assert!(!applies(&[&three], &ctrl(8, 1), &euler));
        assert!(!applies(&[&three], &ctrl(8, 2), &rk4));
    }
}
