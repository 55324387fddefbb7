//! Spong's flexible-joint arm.

use crate::support::{
    bias_from_lagrange, power_balance, rel_diff, symmetric_positive_definite, SplitMix,
};
use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::Mechanism;
use nalgebra::DMatrix;

/// The single link reproduces `I q1dd + m g l sin q1 + k (q1 - q2) = 0`,
/// `J q2dd - k (q1 - q2) = u` to rounding (1e-13 relative).
#[test]
fn single_link_is_the_strict_feedback_benchmark() {
    let (m, l, lc, ic, g, jm, k) = (1.2, 0.9, 0.4, 0.05, 9.81, 0.08, 40.0);
    let arm =
        FlexibleJointArm::single_link(m, l, lc, ic, [0.0, -g], ElasticJoint::new(jm, k)).unwrap();
    assert_eq!((arm.nq(), arm.nu(), arm.n_joints()), (2, 1, 1));
    let i_pivot = ic + m * lc * lc;
    let mut rng = SplitMix::new(21);
    let mut d = arm.make_data::<f64>();
    for _ in 0..100 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let u = [rng.uniform(-10.0, 10.0)];
        let mut qdd = [0.0; 2];
        arm.forward_dynamics(&mut d, &q, &qd, &u, &mut qdd).unwrap();
        let want = [
            -(m * g * lc * q[0].sin() + k * (q[0] - q[1])) / i_pivot,
            (u[0] + k * (q[0] - q[1])) / jm,
        ];
        assert!(rel_diff(&qdd, &want) < 1e-13, "{qdd:?} vs {want:?}");
    }
}

fn two_link_arm() -> FlexibleJointArm {
    let chain = PlanarChain::new(
        vec![
            Link::rigid(1.0, 0.8, 0.4, 0.05).with_friction(0.1),
            Link::rigid(0.7, 0.6, 0.3, 0.02).with_tip(0.2, 0.001),
        ],
        [0.3, -9.81],
    )
    .unwrap();
    let j = ElasticJoint {
        motor_inertia: 0.05,
        stiffness: 60.0,
        damping: 0.4,
        motor_friction: 0.05,
    };
    FlexibleJointArm::new(
        chain,
        vec![
            j,
            ElasticJoint {
                stiffness: 35.0,
                ..j
            },
        ],
    )
    .unwrap()
}

/// Two links: `M` SPD and block diagonal, `h` equals Lagrange's equations (dual numbers,
/// 1e-12), and `dE/dt = qdot^T B u - P_diss` (1e-10).
#[test]
fn two_link_arm_is_consistent() {
    let arm = two_link_arm();
    let mut rng = SplitMix::new(22);
    let mut d = arm.make_data::<f64>();
    let mut m = DMatrix::zeros(4, 4);
    for _ in 0..100 {
        let q: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..4).map(|_| rng.uniform(-4.0, 4.0)).collect();
        arm.mass_matrix(&mut d, &q, &mut m);
        let (asym, pd) = symmetric_positive_definite(&m);
        assert!(asym == 0.0 && pd && m[(0, 2)] == 0.0 && m[(2, 3)] == 0.0);
        let mut h = vec![0.0; 4];
        arm.bias(&mut d, &q, &qd, &mut h);
        assert!(rel_diff(&h, &bias_from_lagrange(&arm, &q, &qd)) < 1e-12);
        let u = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let (de, rhs) = power_balance(&arm, &q, &qd, &u);
        assert!((de - rhs).abs() < 1e-10 * (1.0 + rhs.abs()));
    }
}

#[test]
fn invalid_parameters_are_reported() {
    let bad = |j: ElasticJoint| {
        FlexibleJointArm::single_link(1.0, 1.0, 0.5, 0.1, [0.0, -9.81], j)
            .unwrap_err()
            .field
    };
    assert_eq!(bad(ElasticJoint::new(0.0, 10.0)), "joints[0].motor_inertia");
    assert_eq!(bad(ElasticJoint::new(0.1, f64::NAN)), "joints[0].stiffness");
    assert_eq!(
        bad(ElasticJoint {
            damping: -1.0,
            ..ElasticJoint::new(0.1, 1.0)
        }),
        "joints[0].damping"
    );
    let md = UniformBeam::new(1.0, 1.0, 1.0)
        .unwrap()
        .modal_data(1, BoundaryCondition::ClampedFree, 0.0)
        .unwrap();
    let chain = PlanarChain::new(vec![Link::flexible(md)], [0.0, -9.81]).unwrap();
    assert_eq!(
        FlexibleJointArm::new(chain, vec![ElasticJoint::new(0.1, 1.0)])
            .unwrap_err()
            .field,
        "links[0]"
    );
}
