//! The single flexible link's lane kernel: [`FastLink`]'s forward dynamics under plain state
//! feedback with RK4, run `W` rollouts at a time by the shared [lane driver](super::lane_driver)
//! (so at the width and instruction set of the CPU's level, as the two-link arm).
//!
//! The lanes run [`FastLink`]'s forward dynamics (the Schur complement on the hub row, the
//! constant modal block solved when the model was built) operation for operation, with the
//! same `sin_cos` algorithm ([`Real::sin_cos_fast`] evaluates the vector `sin_cos` on a splat),
//! so a rollout gives the same bits whichever path runs it (`tests/flexcore/lanes_flexible.rs`
//! checks this against [`run_one`] bit for bit at every level).
//!
//! [`run_one`]: super::run_one
//! [`Real::sin_cos_fast`]: crate::scalar::Real::sin_cos_fast

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_driver::{take_buffers, LanePath, LaneStep, NON_FINITE, NOT_SPD, OK};
use super::RolloutConfig;
use crate::control::StateFeedback;
use crate::integrate::{tableau::RK4, IntegratorKind};
use crate::model::flexible_link::FlexibleLink;
use crate::model::flexible_link_fast::FastLink;
use crate::simd::Lanes;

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

/// [`FastLink`]'s constants of `W` rollouts, lane by lane, in worker scratch.
struct LinkConstants<'a, const W: usize> {
    n: usize,
    phi: &'a [Lanes<W>],
    stiffness: &'a [Lanes<W>],
    m22_inv: &'a [Lanes<W>],
    w: &'a [Lanes<W>],
    damping: &'a [Lanes<W>],
    a: &'a [Lanes<W>],
    schur_inertia: Lanes<W>,
    grav_first: Lanes<W>,
    hub_friction: Lanes<W>,
    g_down: Lanes<W>,
    g_x: Lanes<W>,
}

/// The lane kernel of one group: the constants and the RK4 step's buffers (stage derivatives
/// `4 nx`, stage state `nx`, kernel scratch `n`).
pub(super) struct LaneLink<'a, const W: usize> {
    c: LinkConstants<'a, W>,
    stages: &'a mut [Lanes<W>],
    stage: &'a mut [Lanes<W>],
    r1: &'a mut [Lanes<W>],
}

#[inline(always)]
fn gather<const W: usize>(c: &[&FastLink; W], f: impl Fn(&FastLink) -> f64) -> Lanes<W> {
    Lanes::new(std::array::from_fn(|l| f(c[l])))
}

/// Fills the first `len` lanes of `scratch` with component `k` of `f` of every model, and
/// hands them out; `scratch` keeps the rest.
#[inline(always)]
fn gather_slice<'a, const W: usize>(
    scratch: &mut &'a mut [Lanes<W>],
    c: &[&FastLink; W],
    len: usize,
    f: impl Fn(&FastLink) -> &[f64],
) -> &'a [Lanes<W>] {
    let (out, rest) = std::mem::take(scratch).split_at_mut(len);
    for (k, v) in out.iter_mut().enumerate() {
        *v = gather(c, |m| f(m)[k]);
    }
    *scratch = rest;
    out
}

/// Lanes of scratch a group of links with `n` modes takes.
fn scratch_lanes(n: usize) -> usize {
    let nx = 2 * (n + 1);
    3 * n * n + 4 * n + 5 * nx
}

impl<'a, const W: usize> LaneLink<'a, W> {
    /// Loads the constants of `W` models (same mode count) into `scratch`
    /// ([`scratch_lanes`] lanes) and lays out the step's buffers after them.
    #[inline(always)]
    fn load(c: &[&FastLink; W], mut scratch: &'a mut [Lanes<W>]) -> Self {
        let n = c[0].n;
        let nx = 2 * (n + 1);
        let s = &mut scratch;
        let consts = LinkConstants {
            n,
            phi: gather_slice(s, c, n * n, |m| &m.phi),
            stiffness: gather_slice(s, c, n * n, |m| &m.stiffness),
            m22_inv: gather_slice(s, c, n * n, |m| &m.m22_inv),
            w: gather_slice(s, c, n, |m| &m.schur_coupling),
            damping: gather_slice(s, c, n, |m| &m.damping),
            a: gather_slice(s, c, n, |m| &m.grav_modal),
            schur_inertia: gather(c, |m| m.schur_inertia),
            grav_first: gather(c, |m| m.grav_first),
            hub_friction: gather(c, |m| m.hub_friction),
            g_down: gather(c, |m| m.g_down),
            g_x: gather(c, |m| m.g_x),
        };
        let [stages, stage, r1] = take_buffers(s, [4 * nx, nx, n]);
        Self {
            c: consts,
            stages,
            stage,
            r1,
        }
    }
}

impl<const W: usize> LinkConstants<'_, W> {
    /// `xdot = f(x, u)` (`x`, `xdot`: `2 (n + 1)`; `r1`: `n` scratch); mirrors
    /// `Mechanism::state_derivative` with [`FastLink::forward_dynamics`]. Returns per lane
    /// `OK` or the failure the scalar kernel reports.
    #[inline(always)]
    fn kernel(
        &self,
        n: usize,
        x: &[Lanes<W>],
        u: Lanes<W>,
        r1: &mut [Lanes<W>],
        xdot: &mut [Lanes<W>],
    ) -> [u8; W] {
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
        let zero = Lanes::<W>::splat(0.0);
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
        let h0 = Lanes::<W>::splat(2.0) * thd * coriolis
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
        for l in 0..W {
            inputs[l] = if sigma[l].is_finite() && r0[l].is_finite() {
                0.0
            } else {
                f64::NAN
            };
        }
        let mut bad = [OK; W];
        let mut probe = Lanes::<W>::new(inputs);
        for i in 0..n {
            // `v * 0` is NaN exactly when `v` is not finite.
            probe += r1[i] * zero;
        }
        let mut out = zero;
        for v in qdd.iter() {
            out += *v * zero;
        }
        let (probe, out) = (probe.to_array(), out.to_array());
        for l in 0..W {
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
}

impl<const W: usize> LaneLink<'_, W> {
    /// One RK4 step in place (`x`: `nx`) at mode count `n`; mirrors `integrate::explicit::step`
    /// with the RK4 tableau, which stops at the first failing stage: that stage's failure is
    /// the lane's. Returns per lane `OK` or the failure the scalar kernel reports.
    // Written out rather than through `lanes_rk4::rk4_step` (same operations, same bits): the
    // closure form ran 17 % slower at 8 modes (4.4-4.6 against 5.4-5.5 M steps/s, N = 256,
    // idle, `benchmarks/rollout_flexible.py`), the same at 3.
    #[inline(always)]
    fn rk4_n(&mut self, n: usize, x: &mut [Lanes<W>], u: Lanes<W>, h: Lanes<W>) -> [u8; W] {
        let nx = 2 * (n + 1);
        let x = &mut x[..nx];
        let stages = &mut self.stages[..4 * nx];
        let stage = &mut self.stage[..nx];
        let zero = Lanes::<W>::splat(0.0);
        let mut bad = [OK; W];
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
            let failed = self.c.kernel(n, stage, u, self.r1, &mut rest[..nx]);
            for l in 0..W {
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

impl<const W: usize> LaneStep<W> for LaneLink<'_, W> {
    #[inline(always)]
    fn rk4(&mut self, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]> {
        // One instance per mode count up to 8, so that every loop below has a constant length.
        let bad = match self.c.n {
            1 => self.rk4_n(1, x, u[0], h),
            2 => self.rk4_n(2, x, u[0], h),
            3 => self.rk4_n(3, x, u[0], h),
            4 => self.rk4_n(4, x, u[0], h),
            5 => self.rk4_n(5, x, u[0], h),
            6 => self.rk4_n(6, x, u[0], h),
            7 => self.rk4_n(7, x, u[0], h),
            8 => self.rk4_n(8, x, u[0], h),
            n => self.rk4_n(n, x, u[0], h),
        };
        if bad.iter().all(|&b| b == OK) {
            None
        } else {
            Some(bad)
        }
    }
}

impl LanePath for FlexibleLink {
    type Step<'a, const W: usize> = LaneLink<'a, W>;

    fn scratch_lanes(&self) -> usize {
        scratch_lanes(self.n_modes())
    }

    #[inline(always)]
    fn load<'a, const W: usize>(
        models: &[&'a Self; W],
        scratch: &'a mut [Lanes<W>],
    ) -> LaneLink<'a, W> {
        let fast = models.map(|m| m.fast_path().expect("checked by `applies`"));
        LaneLink::load(&fast, scratch)
    }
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
        // A law of the given sizes: `applies` looks at the sizes only.
        let ctrl = StateFeedback::zero;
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
