//! The planar chain's lane kernel (rigid and flexible links): its fast assembly and Cholesky
//! solve ([`ChainLanes`], [`solve_spd_lanes`]) under plain state feedback with RK4, run `W`
//! rollouts at a time by the shared [lane driver](super::lane_driver).
//!
//! The lanes run [`PlanarChain`]'s forward dynamics operation for operation (`M` and `h` by the
//! fast assembly, `qdd = M^-1 (B u - h)` by the flat Cholesky), so a rollout gives the same bits
//! whichever path, width or CPU level runs it (`tests/flexcore/lanes_chain.rs` checks this
//! against [`run_one`](super::run_one) bit for bit at every level).

use super::lane_driver::{take_buffers, LanePath, LaneStep, NON_FINITE, NOT_SPD, OK};
use super::lanes_rk4::{failures, rk4_step, LaneRhs};
use super::RolloutConfig;
use crate::control::StateFeedback;
use crate::integrate::IntegratorKind;
use crate::model::planar_chain::{
    solve_spd_lanes, ChainLanes, PlanarChain, LANE_NON_FINITE, LANE_NOT_SPD, LANE_OK,
};
use crate::model::Mechanism;
use crate::simd::Lanes;

// The model's lane codes are the driver's.
const _: () = assert!(LANE_OK == OK && LANE_NON_FINITE == NON_FINITE && LANE_NOT_SPD == NOT_SPD);

/// Whether the lane path serves this batch: chains whose forward dynamics is the plain
/// assembly ([`PlanarChain::lane_kernel`]), of one structure and one set of actuated joints, a
/// plain state feedback over the whole state, RK4.
pub(super) fn applies(
    models: &[&PlanarChain],
    controller: &StateFeedback,
    cfg: &RolloutConfig,
) -> bool {
    let first = models[0];
    let Some(k0) = first.lane_kernel() else {
        return false;
    };
    cfg.integrator == IntegratorKind::Rk4
        && controller.nx == first.nx()
        && controller.nu == first.nu()
        && models.iter().all(|m| {
            m.actuated_joints() == first.actuated_joints()
                && m.lane_kernel().is_some_and(|k| k0.same_lane_structure(k))
        })
}

/// The lane kernel of one group: the assembly, the inputs' joints, and the step's buffers
/// (stage derivatives `4 nx`, stage state `nx`, `M` `nq^2`, `h` `nq`).
pub(super) struct LaneChain<'a, const W: usize> {
    chain: ChainLanes<'a, W>,
    inputs: &'a [usize],
    stages: &'a mut [Lanes<W>],
    stage: &'a mut [Lanes<W>],
    mass: &'a mut [Lanes<W>],
    bias: &'a mut [Lanes<W>],
}

/// Lanes of the step's buffers of a chain of `nq` coordinates.
fn buffer_lanes(nq: usize) -> usize {
    let nx = 2 * nq;
    5 * nx + nq * nq + nq
}

impl<const W: usize> LaneChain<'_, W> {
    /// One RK4 step in place at `nq` coordinates.
    #[inline(always)]
    fn rk4_n(&mut self, nq: usize, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> [u8; W] {
        let Self {
            chain,
            inputs,
            stages,
            stage,
            mass,
            bias,
        } = self;
        let mut rhs = ChainRhs {
            nq,
            chain,
            inputs,
            u,
            mass: &mut mass[..nq * nq],
            bias: &mut bias[..nq],
        };
        rk4_step(&mut x[..2 * nq], h, stages, stage, &mut rhs)
    }
}

/// The chain's `xdot = f(x, u)` at `nq` coordinates, as `Mechanism::state_derivative` with
/// `PlanarChain`.
struct ChainRhs<'r, 'a, const W: usize> {
    nq: usize,
    chain: &'r mut ChainLanes<'a, W>,
    inputs: &'r [usize],
    u: &'r [Lanes<W>],
    mass: &'r mut [Lanes<W>],
    bias: &'r mut [Lanes<W>],
}

impl<const W: usize> LaneRhs<W> for ChainRhs<'_, '_, W> {
    // Inlined where the build's target lacks AVX-512 (see `LaneRhs`); in a build for an
    // AVX-512 CPU every function has its instruction set, and LLVM's choice ran faster.
    #[cfg_attr(not(target_feature = "avx512f"), inline(always))]
    #[cfg_attr(target_feature = "avx512f", inline)]
    fn eval(&mut self, x: &[Lanes<W>], xdot: &mut [Lanes<W>]) -> [u8; W] {
        let nq = self.nq;
        let (q, qd) = x.split_at(nq);
        let (qdot_out, qdd) = xdot.split_at_mut(nq);
        qdot_out.copy_from_slice(qd);
        self.chain.mass_and_bias(nq, q, qd, self.mass, self.bias);
        for (o, h) in qdd.iter_mut().zip(self.bias.iter()) {
            *o = -*h;
        }
        for (col, &joint) in self.inputs.iter().enumerate() {
            qdd[joint] += self.u[col];
        }
        solve_spd_lanes(self.mass, qdd)
    }
}

impl<const W: usize> LaneStep<W> for LaneChain<'_, W> {
    #[inline(always)]
    fn rk4(&mut self, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]> {
        // One instance for every size: with the right-hand side inlined (`LaneRhs`), one per
        // size up to 8 coordinates (as there was) made the build 3x longer.
        let nq = self.chain.nq();
        failures(self.rk4_n(nq, x, u, h))
    }
}

impl LanePath for PlanarChain {
    type Step<'a, const W: usize> = LaneChain<'a, W>;

    fn scratch_lanes(&self) -> usize {
        let kernel = self.lane_kernel().expect("checked by `applies`");
        kernel.lane_scratch() + buffer_lanes(self.nq())
    }

    #[inline(always)]
    fn load<'a, const W: usize>(
        models: &[&'a Self; W],
        scratch: &'a mut [Lanes<W>],
    ) -> LaneChain<'a, W> {
        let kernels = models.map(|m| m.lane_kernel().expect("checked by `applies`"));
        let (chain, mut rest) = ChainLanes::load(&kernels, scratch);
        let nq = models[0].nq();
        let [stages, stage, mass, bias] = take_buffers(&mut rest, [8 * nq, 2 * nq, nq * nq, nq]);
        LaneChain {
            chain,
            inputs: models[0].actuated_joints(),
            stages,
            stage,
            mass,
            bias,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{BoundaryCondition, UniformBeam};
    use crate::model::chain_link::Link;

    /// A law of the given sizes: `applies` looks at the sizes only.
    fn feedback(nx: usize, nu: usize) -> StateFeedback {
        StateFeedback::zero(nx, nu)
    }

    fn flexible(modes: usize, ei: f64) -> Link {
        let md = UniformBeam::new(1.0, 1.0, ei)
            .unwrap()
            .modal_data(modes, BoundaryCondition::ClampedFree, 0.01)
            .unwrap();
        Link::flexible(md).with_joint_inertia(0.1)
    }

    /// The batches of `tests/flexcore/lanes_chain.rs` take this path (there the results are
    /// compared with the scalar engine; here, that the comparison is with the lanes).
    #[test]
    fn the_lane_path_serves_chains_of_one_structure_under_state_feedback_with_rk4() {
        let g = [0.0, -9.81];
        let two = |ei: f64| {
            PlanarChain::new(
                vec![flexible(2, ei), flexible(2, 2.0 * ei).with_tip(0.1, 0.0)],
                g,
            )
            .unwrap()
        };
        let (a, b) = (two(10.0), two(20.0));
        let rigid = PlanarChain::new(
            vec![
                Link::rigid(1.0, 0.8, 0.4, 0.05),
                Link::rigid(1.0, 0.8, 0.4, 0.05).passive(),
            ],
            g,
        )
        .unwrap();
        let rk4 = RolloutConfig::new(0.001, 10, IntegratorKind::Rk4);
        assert!(applies(&[&a], &feedback(12, 2), &rk4));
        assert!(applies(&[&a, &b], &feedback(12, 2), &rk4));
        assert!(applies(&[&rigid], &feedback(4, 1), &rk4));
        // Other mode counts, another payload pattern, other inputs, another integrator.
        let three = PlanarChain::new(vec![flexible(3, 10.0), flexible(1, 10.0)], g).unwrap();
        assert!(!applies(&[&a, &three], &feedback(12, 2), &rk4));
        let bare = PlanarChain::new(vec![flexible(2, 10.0), flexible(2, 20.0)], g).unwrap();
        assert!(!applies(&[&a, &bare], &feedback(12, 2), &rk4));
        let elbow = PlanarChain::new(
            vec![
                Link::rigid(1.0, 0.8, 0.4, 0.05).passive(),
                Link::rigid(1.0, 0.8, 0.4, 0.05),
            ],
            g,
        )
        .unwrap();
        assert!(!applies(&[&rigid, &elbow], &feedback(4, 1), &rk4));
        let euler = RolloutConfig::new(0.001, 10, IntegratorKind::Euler);
        assert!(!applies(&[&a], &feedback(12, 2), &euler));
    }

    #[test]
    fn a_joint_drive_or_an_input_limit_keeps_a_chain_off_the_lanes() {
        use crate::model::joint_extras::JointDrive;
        let g = [0.0, -9.81];
        let rk4 = RolloutConfig::new(0.001, 10, IntegratorKind::Rk4);
        let chain = || PlanarChain::new(vec![flexible(2, 10.0), flexible(2, 20.0)], g).unwrap();
        let none = [JointDrive::NONE; 2];
        let plain = chain().with_drives(&none, 0).unwrap();
        assert!(applies(&[&plain], &feedback(12, 2), &rk4));
        let geared = JointDrive {
            gear: 3.0,
            ..JointDrive::NONE
        };
        let limited = JointDrive {
            input_max: 1.0,
            ..JointDrive::NONE
        };
        for drive in [geared, limited] {
            let driven = chain().with_drives(&[JointDrive::NONE, drive], 0).unwrap();
            assert!(!applies(&[&driven], &feedback(12, 2), &rk4));
            assert!(!applies(&[&plain, &driven], &feedback(12, 2), &rk4));
        }
        let delayed = chain().with_drives(&none, 2).unwrap();
        assert!(!applies(&[&delayed], &feedback(12, 2), &rk4));
    }
}
