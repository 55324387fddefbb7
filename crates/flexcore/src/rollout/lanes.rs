//! The two-link arm's lane kernel: the closed-form two-link arm under plain state feedback
//! with RK4, run `W` rollouts at a time by the shared [lane driver](super::lane_driver).
//!
//! This is the benchmark case of the field (an Acrobot balanced by LQR) and the one where the
//! scalar engine is bound by two `sin_cos` per right-hand side. Here one vector `sin_cos` serves
//! `W` rollouts. The lanes reproduce the scalar path operation for operation (the same
//! formulas in the same order, the same `sin_cos`: [`Real::sin_cos_fast`] evaluates the lane
//! `sin_cos` on one lane; the same angle wrapping and clamping), so a rollout gives the same
//! bits whichever path, width or CPU level runs it; the tests in `tests/flexcore/lanes.rs`
//! check this bit for bit against [`run_one`](super::run_one) at every level the CPU has.
//!
//! [`Real::sin_cos_fast`]: crate::scalar::Real::sin_cos_fast

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_driver::{self, LanePath, LaneStep, NON_FINITE, NOT_SPD, OK};
use super::{RolloutConfig, StatusCode};
use crate::control::StateFeedback;
use crate::integrate::{tableau::RK4, IntegratorKind};
use crate::model::two_link::{TwoLinkArm, TwoLinkConstants};
use crate::simd::{Lanes, Mask};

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
        u: &[Lanes<W>],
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
    fn rk4(&self, x: &mut [Lanes<W>; 4], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]> {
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
    /// One checked RK4 interval of the live lanes (the simulator's step):
    /// [`lane_driver::step_checked`] with this kernel.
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
        let mut kernel = *self;
        lane_driver::step_checked(&mut kernel, x, &mut next, u, h, bound, live, all_live)
    }
}

impl<const W: usize> LaneStep<W> for LaneModel<W> {
    #[inline(always)]
    fn rk4(&mut self, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]> {
        let x: &mut [Lanes<W>; 4] = x
            .first_chunk_mut()
            .expect("the two-link arm's state has four components");
        LaneModel::rk4(self, x, u, h)
    }

    #[inline(always)]
    fn state_len(&self) -> Option<usize> {
        Some(4)
    }
}

impl LanePath for TwoLinkArm {
    type Step<'a, const W: usize> = LaneModel<W>;

    fn scratch_lanes(&self) -> usize {
        0
    }

    #[inline(always)]
    fn load<'a, const W: usize>(models: &[&'a Self; W], _: &'a mut [Lanes<W>]) -> LaneModel<W> {
        LaneModel::new(&models.map(|m| m.constants()))
    }
}
