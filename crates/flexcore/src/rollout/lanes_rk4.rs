//! RK4 over SIMD lanes for the lane kernels that give their right-hand side as a [`LaneRhs`]
//! (`lanes_chain`, `lanes_flexible_joint`): `integrate::explicit::step` with the RK4 tableau,
//! operation for operation.

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_driver::OK;
use crate::integrate::tableau::RK4;
use crate::simd::Lanes;

/// A lane kernel's right-hand side `xdot = f(x, u)` for [`rk4_step`], returning per lane `OK`
/// or its failure. A trait, not a closure, so that its `#[inline(always)]` implementation is
/// compiled inside the level's `#[target_feature]` function: a closure LLVM chose not to inline
/// (it did, for these large bodies called from four stages) became a function of its own,
/// compiled for the build's target; in a portable build that was SSE2 at every width, and at 8
/// lanes one call per 512-bit intrinsic (the chain ran at 0.05x its native speed).
pub(super) trait LaneRhs<const W: usize> {
    fn eval(&mut self, x: &[Lanes<W>], xdot: &mut [Lanes<W>]) -> [u8; W];
}

/// One RK4 step of `x` (`nx` lanes) in place with step `h`; `rhs` is the model's
/// `xdot = f(x, u)` ([`LaneRhs`]). `stages`: `4 nx` lanes, `stage`:
/// `nx`. The scalar integrator stops at the first failing stage: that stage's failure is the
/// lane's (the lane's state is then discarded by the driver).
#[inline(always)]
pub(super) fn rk4_step<const W: usize>(
    x: &mut [Lanes<W>],
    h: Lanes<W>,
    stages: &mut [Lanes<W>],
    stage: &mut [Lanes<W>],
    rhs: &mut impl LaneRhs<W>,
) -> [u8; W] {
    let nx = x.len();
    let stages = &mut stages[..4 * nx];
    let stage = &mut stage[..nx];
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
        let failed = rhs.eval(stage, &mut rest[..nx]);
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

/// `None` when every lane is [`OK`], else the codes.
#[inline(always)]
pub(super) fn failures<const W: usize>(bad: [u8; W]) -> Option<[u8; W]> {
    if bad.iter().all(|&b| b == OK) {
        None
    } else {
        Some(bad)
    }
}
