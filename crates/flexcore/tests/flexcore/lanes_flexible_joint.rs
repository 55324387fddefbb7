//! The SIMD lane path of the flexible-joint arm (state feedback, RK4) against the scalar
//! engine, bit for bit: same records, inputs, final states and statuses, for batch sizes 1 to
//! 9, one to three joints (with torsional damping and motor friction; every motor is an input),
//! per-rollout models, wrapping, saturation, strides, 1 and 2 threads, and
//! rollouts that fail part-way (diverged, overflowed), at every SIMD level the CPU has.

use crate::lanes_chain::{joint_pd, states};
use crate::lanes_harness::{assert_identical, at_every_level, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::integrate::IntegratorKind;
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::rollout::{RolloutConfig, StatusCode};
use flexcore::Mechanism;

/// An arm of `n` (1 to 3) rigid links under gravity, every value scaled by `s` around the
/// benchmark's arm (links 1 kg x 0.8 m and 0.6 kg x 0.6 m, springs 80 and 40 N m/rad).
fn arm(n: usize, s: f64) -> FlexibleJointArm {
    let links = [
        Link::rigid(1.0 * s, 0.8, 0.4, 0.05).with_friction(0.05),
        Link::rigid(0.6, 0.6 * s, 0.3, 0.02).with_tip(0.1, 0.001),
        Link::rigid(0.4, 0.5, 0.25 * s, 0.01).with_tip(0.2 * s, 0.0),
    ];
    let joints = [
        ElasticJoint {
            motor_inertia: 0.3 * s,
            stiffness: 80.0,
            damping: 0.5,
            motor_friction: 0.1 * s,
        },
        ElasticJoint {
            motor_inertia: 0.1,
            stiffness: 40.0 * s,
            damping: 0.2 * s,
            motor_friction: 0.05,
        },
        ElasticJoint::new(0.05, 20.0 * s),
    ];
    let chain = PlanarChain::new(links[..n].to_vec(), [0.3 * s, -9.81]).unwrap();
    FlexibleJointArm::new(chain, joints[..n].to_vec()).unwrap()
}

/// A PD of the motors (coordinates `n .. 2 n`) towards 0.5 rad.
fn motor_pd(a: &FlexibleJointArm, wrap: bool, limit: f64) -> flexcore::control::StateFeedback {
    let motors: Vec<usize> = (a.nu()..2 * a.nu()).collect();
    joint_pd(a, &motors, wrap, limit)
}

#[test]
fn joint_arm_lanes_equal_scalar_for_every_batch_size_and_thread_count() {
    let cfg = RolloutConfig::new(0.0005, 150, IntegratorKind::Rk4);
    for joints in 1..=3 {
        let a = arm(joints, 1.0);
        let ctrl = motor_pd(&a, false, f64::INFINITY);
        for n in 1..=9 {
            let x0 = states(&a, n, 1.0, 1.0, 0.5, 300 + n as u64);
            let models = std::slice::from_ref(&a);
            let slow = via_scalar(models, &ctrl, &x0, &cfg);
            assert!(slow.st.iter().all(|s| s.code == StatusCode::Ok));
            at_every_level(|level| {
                for threads in [Some(1), Some(2)] {
                    let fast = via_engine(models, &ctrl, &x0, &cfg, threads);
                    assert_identical(
                        &fast,
                        &slow,
                        &format!("{joints} joints, N = {n}, {threads:?}, {level:?}"),
                    );
                }
            });
        }
    }
}

#[test]
fn joint_arm_lanes_equal_scalar_with_per_rollout_models_strides_wrap_and_saturation() {
    let mut rng = SplitMix(17);
    let n = 11;
    let models: Vec<FlexibleJointArm> = (0..n).map(|_| arm(3, rng.uniform(0.7, 1.3))).collect();
    let ctrl = motor_pd(&models[0], true, 3.0);
    let mut cfg = RolloutConfig::new(0.0005, 401, IntegratorKind::Rk4);
    cfg.control_every = 4;
    cfg.record_every = 5;
    let x0 = states(&models[0], n, 3.0, 3.0, 1.0, 17);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    assert!(
        slow.u.iter().any(|v| v.abs() == 3.0),
        "the torque limit never acted: the test needs it"
    );
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, None);
        assert_identical(&fast, &slow, &format!("per-rollout arms, {level:?}"));
    });
    cfg.record_every = 0;
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("summary mode, {level:?}"));
    });
}

#[test]
fn joint_arm_lanes_flag_failures_like_scalar() {
    // A state bound that the rollouts with large spring stretch leave (diverged) and link
    // rates so large that the bias overflows (non-finite), beside rollouts that run to the end.
    let a = arm(2, 1.0);
    let ctrl = motor_pd(&a, false, f64::INFINITY);
    let mut cfg = RolloutConfig::new(0.0005, 300, IntegratorKind::Rk4);
    cfg.state_bound = 4.0;
    cfg.record_every = 3;
    let mut x0 = states(&a, 10, 0.5, 0.5, 0.2, 21);
    let nx = a.nx();
    for i in [1, 6] {
        x0[i * nx] = 2.0;
        x0[i * nx + 2] = -1.5;
    }
    x0[3 * nx + 4] = 1e200;
    let models = std::slice::from_ref(&a);
    let slow = via_scalar(models, &ctrl, &x0, &cfg);
    let has = |code| slow.st.iter().any(|s| s.code == code);
    assert!(has(StatusCode::NonFinite), "{:?}", slow.st);
    assert!(has(StatusCode::Diverged), "{:?}", slow.st);
    assert!(has(StatusCode::Ok), "{:?}", slow.st);
    at_every_level(|level| {
        for threads in [Some(1), Some(2)] {
            let fast = via_engine(models, &ctrl, &x0, &cfg, threads);
            assert_identical(&fast, &slow, &format!("failures, {threads:?}, {level:?}"));
        }
    });
}
