//! The flexible-joint arm's lane kernel: the rigid chain's assembly and Cholesky solve
//! ([`ChainLanes`], [`solve_spd_lanes`]) on the link side, the springs, dampers and motors
//! around it, under plain state feedback with RK4, run `W` rollouts at a time by the shared
//! [lane driver](super::lane_driver).
//!
//! The lanes run [`FlexibleJointArm`]'s forward dynamics operation for operation, so a rollout
//! gives the same bits whichever path, width or CPU level runs it
//! (`tests/flexcore/lanes_flexible_joint.rs` checks this against [`run_one`](super::run_one)
//! bit for bit at every level).

use super::lane_driver::{take_buffers, LanePath, LaneStep};
use super::lanes_rk4::{failures, rk4_step, LaneRhs};
use super::RolloutConfig;
use crate::control::StateFeedback;
use crate::integrate::IntegratorKind;
use crate::model::flexible_joint::FlexibleJointArm;
use crate::model::planar_chain::{solve_spd_lanes, ChainLanes};
use crate::model::Mechanism;
use crate::simd::Lanes;

/// Whether the lane path serves this batch: arms whose forward dynamics is the plain chain
/// assembly with the joints' transmissions ([`FlexibleJointArm::lane_kernel`]), of one
/// structure, a plain state feedback over the whole state, RK4.
pub(super) fn applies(
    models: &[&FlexibleJointArm],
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
        && models
            .iter()
            .all(|m| m.lane_kernel().is_some_and(|k| k0.same_lane_structure(k)))
}

/// The lane kernel of one group: the link side's assembly, the joints' constants (`n` lanes
/// each), and the step's buffers (stage derivatives `4 nx`, stage state `nx`, the link block of
/// `M` `n^2` and of `h` `n`).
pub(super) struct LaneJointArm<'a, const W: usize> {
    chain: ChainLanes<'a, W>,
    stiffness: &'a [Lanes<W>],
    damping: &'a [Lanes<W>],
    motor_friction: &'a [Lanes<W>],
    motor_inertia: &'a [Lanes<W>],
    stages: &'a mut [Lanes<W>],
    stage: &'a mut [Lanes<W>],
    mass: &'a mut [Lanes<W>],
    bias: &'a mut [Lanes<W>],
}

/// Lanes of the joints' constants and the step's buffers of an arm of `n` joints.
fn buffer_lanes(n: usize) -> usize {
    let nx = 4 * n;
    4 * n + 5 * nx + n * n + n
}

impl<const W: usize> LaneStep<W> for LaneJointArm<'_, W> {
    #[inline(always)]
    fn rk4(&mut self, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> Option<[u8; W]> {
        // One instance for every joint count (see the chain's kernel).
        let n = self.chain.nq();
        failures(self.rk4_n(n, x, u, h))
    }
}

impl<const W: usize> LaneJointArm<'_, W> {
    /// One RK4 step in place at `n` joints.
    #[inline(always)]
    fn rk4_n(&mut self, n: usize, x: &mut [Lanes<W>], u: &[Lanes<W>], h: Lanes<W>) -> [u8; W] {
        let Self {
            chain,
            stiffness,
            damping,
            motor_friction,
            motor_inertia,
            stages,
            stage,
            mass,
            bias,
        } = self;
        let mut rhs = JointArmRhs {
            n,
            chain,
            stiffness: &stiffness[..n],
            damping: &damping[..n],
            motor_friction: &motor_friction[..n],
            motor_inertia: &motor_inertia[..n],
            u,
            mass: &mut mass[..n * n],
            bias: &mut bias[..n],
        };
        rk4_step(&mut x[..4 * n], h, stages, stage, &mut rhs)
    }
}

/// The arm's `xdot = f(x, u)` at `n` joints, as `Mechanism::state_derivative` with
/// `FlexibleJointArm`.
struct JointArmRhs<'r, 'a, const W: usize> {
    n: usize,
    chain: &'r mut ChainLanes<'a, W>,
    stiffness: &'r [Lanes<W>],
    damping: &'r [Lanes<W>],
    motor_friction: &'r [Lanes<W>],
    motor_inertia: &'r [Lanes<W>],
    u: &'r [Lanes<W>],
    mass: &'r mut [Lanes<W>],
    bias: &'r mut [Lanes<W>],
}

impl<const W: usize> LaneRhs<W> for JointArmRhs<'_, '_, W> {
    // Inlined where the build's target lacks AVX-512 (see `LaneRhs`); in a build for an
    // AVX-512 CPU every function has its instruction set, and LLVM's choice ran faster.
    #[cfg_attr(not(target_feature = "avx512f"), inline(always))]
    #[cfg_attr(target_feature = "avx512f", inline)]
    fn eval(&mut self, x: &[Lanes<W>], xdot: &mut [Lanes<W>]) -> [u8; W] {
        let n = self.n;
        let (q, qd) = x.split_at(2 * n);
        let (qdot_out, qdd) = xdot.split_at_mut(2 * n);
        qdot_out.copy_from_slice(qd);
        self.chain
            .mass_and_bias(n, &q[..n], &qd[..n], self.mass, self.bias);
        for i in 0..n {
            let tau = self.stiffness[i] * (q[i] - q[n + i]) + self.damping[i] * (qd[i] - qd[n + i]);
            qdd[i] = -self.bias[i] - tau;
            qdd[n + i] =
                (self.u[i] + tau - self.motor_friction[i] * qd[n + i]) / self.motor_inertia[i];
        }
        solve_spd_lanes(self.mass, &mut qdd[..n])
    }
}

/// Hands out `n` lanes of `scratch` filled with `f` of every model's joints.
#[inline(always)]
fn gather_joints<'a, const W: usize>(
    scratch: &mut &'a mut [Lanes<W>],
    models: &[&FlexibleJointArm; W],
    f: impl Fn(&crate::model::flexible_joint::ElasticJoint) -> f64,
) -> &'a [Lanes<W>] {
    let n = models[0].joints().len();
    let (out, rest) = std::mem::take(scratch).split_at_mut(n);
    for (i, v) in out.iter_mut().enumerate() {
        *v = Lanes::new(std::array::from_fn(|l| f(&models[l].joints()[i])));
    }
    *scratch = rest;
    out
}

impl LanePath for FlexibleJointArm {
    type Step<'a, const W: usize> = LaneJointArm<'a, W>;

    fn scratch_lanes(&self) -> usize {
        let kernel = self.lane_kernel().expect("checked by `applies`");
        kernel.lane_scratch() + buffer_lanes(self.nu())
    }

    #[inline(always)]
    fn load<'a, const W: usize>(
        models: &[&'a Self; W],
        scratch: &'a mut [Lanes<W>],
    ) -> LaneJointArm<'a, W> {
        let kernels = models.map(|m| m.lane_kernel().expect("checked by `applies`"));
        let (chain, mut rest) = ChainLanes::load(&kernels, scratch);
        let n = models[0].nu();
        let s = &mut rest;
        let stiffness = gather_joints(s, models, |j| j.stiffness);
        let damping = gather_joints(s, models, |j| j.damping);
        let motor_friction = gather_joints(s, models, |j| j.motor_friction);
        let motor_inertia = gather_joints(s, models, |j| j.motor_inertia);
        let [stages, stage, mass, bias] = take_buffers(s, [16 * n, 4 * n, n * n, n]);
        LaneJointArm {
            chain,
            stiffness,
            damping,
            motor_friction,
            motor_inertia,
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
    use crate::model::chain_link::Link;
    use crate::model::flexible_joint::ElasticJoint;
    use crate::model::planar_chain::PlanarChain;

    /// The batches of `tests/flexcore/lanes_flexible_joint.rs` take this path.
    #[test]
    fn the_lane_path_serves_flexible_joint_arms_under_state_feedback_with_rk4() {
        let arm = |links: usize, k: f64| {
            let chain =
                PlanarChain::new(vec![Link::rigid(1.0, 0.8, 0.4, 0.05); links], [0.0, -9.81])
                    .unwrap();
            FlexibleJointArm::new(chain, vec![ElasticJoint::new(0.1, k); links]).unwrap()
        };
        let (a, b, c) = (arm(2, 40.0), arm(2, 80.0), arm(3, 40.0));
        // A law of the given sizes: `applies` looks at the sizes only.
        let ctrl = StateFeedback::zero;
        let rk4 = RolloutConfig::new(0.001, 10, IntegratorKind::Rk4);
        assert!(applies(&[&a], &ctrl(8, 2), &rk4));
        assert!(applies(&[&a, &b], &ctrl(8, 2), &rk4));
        assert!(!applies(&[&a, &c], &ctrl(8, 2), &rk4));
        let euler = RolloutConfig::new(0.001, 10, IntegratorKind::Euler);
        assert!(!applies(&[&a], &ctrl(8, 2), &euler));
        // A drive term or an input limit on any motor: the scalar path.
        use crate::model::joint_extras::JointDrive;
        let none = [JointDrive::NONE; 2];
        assert!(applies(
            &[&arm(2, 40.0).with_drives(&none, 0).unwrap()],
            &ctrl(8, 2),
            &rk4
        ));
        let rotor = JointDrive {
            rotor_inertia: 0.01,
            ..JointDrive::NONE
        };
        let limited = JointDrive {
            input_min: -2.0,
            ..JointDrive::NONE
        };
        for drive in [rotor, limited] {
            let driven = arm(2, 40.0)
                .with_drives(&[drive, JointDrive::NONE], 0)
                .unwrap();
            assert!(!applies(&[&driven], &ctrl(8, 2), &rk4));
            assert!(!applies(&[&a, &driven], &ctrl(8, 2), &rk4));
        }
        let delayed = arm(2, 40.0).with_drives(&none, 1).unwrap();
        assert!(!applies(&[&delayed], &ctrl(8, 2), &rk4));
    }
}
