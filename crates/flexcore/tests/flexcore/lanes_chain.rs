//! The SIMD lane path of the planar chain (state feedback, RK4) against the scalar engine, bit
//! for bit: same records, inputs, final states and statuses, for batch sizes 1 to 9 around the
//! lane widths (4, 8), chains with rigid and flexible links (payloads, passive joints, joint
//! friction, centrifugal stiffening, oblique gravity), per-rollout models, angle wrapping,
//! saturation, control and record strides, 1 and 2 threads, and rollouts that fail part-way
//! (diverged, overflowed, an indefinite mass matrix), at every SIMD level the CPU has.

use crate::lanes_harness::{assert_identical, at_every_level, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::beam::{BoundaryCondition, ModalData, UniformBeam};
use flexcore::control::StateFeedback;
use flexcore::integrate::IntegratorKind;
use flexcore::model::chain_link::Link;
use flexcore::model::planar_chain::PlanarChain;
use flexcore::rollout::{RolloutConfig, StatusCode};
use flexcore::Mechanism;

pub fn modal(l: f64, rho: f64, ei: f64, n: usize, zeta: f64) -> ModalData {
    UniformBeam::new(l, rho, ei)
        .unwrap()
        .modal_data(n, BoundaryCondition::ClampedFree, zeta)
        .unwrap()
}

/// Chains covering every branch of the fast assembly (those of `planar_chain_fast.rs`): one
/// flexible link, two flexible links with an end payload, a rigid two-link arm with payloads
/// and a passive elbow, a mixed three-link chain with centrifugal stiffening, and a flexible
/// link after a rigid one with no end payload (the last payload pass skipped).
fn chains(scale: f64) -> Vec<(&'static str, PlanarChain)> {
    let s = scale;
    vec![
        (
            "one flexible link",
            PlanarChain::new(
                vec![Link::flexible(modal(1.2, 0.8 * s, 12.0, 4, 0.02))
                    .with_joint_inertia(0.15 * s)
                    .with_tip(0.3 * s, 0.004)
                    .with_friction(0.05)],
                [0.7, -9.81],
            )
            .unwrap(),
        ),
        (
            "two flexible links",
            PlanarChain::new(
                vec![
                    Link::flexible(modal(1.0, 1.0 * s, 50.0, 2, 0.01)).with_joint_inertia(0.1),
                    Link::flexible(modal(0.8, 0.8, 25.0 * s, 2, 0.01))
                        .with_joint_inertia(0.05)
                        .with_tip(0.1 * s, 0.0),
                ],
                [0.0, -9.81],
            )
            .unwrap(),
        ),
        (
            "rigid two-link, passive elbow",
            PlanarChain::new(
                vec![
                    Link::rigid(1.3 * s, 0.8, 0.35, 0.07)
                        .with_tip(0.2, 0.01)
                        .with_friction(0.1),
                    Link::rigid(0.9, 1.1, 0.55 * s, 0.11)
                        .with_tip(0.3, 0.02)
                        .passive(),
                ],
                [0.0, -9.81],
            )
            .unwrap(),
        ),
        (
            "mixed three-link, stiffened",
            PlanarChain::with_centrifugal_stiffening(
                vec![
                    Link::flexible(modal(1.0, 1.0, 15.0 * s, 2, 0.03))
                        .with_joint_inertia(0.1)
                        .with_tip(0.2, 0.003)
                        .with_friction(0.2),
                    Link::rigid(0.7 * s, 0.6, 0.25, 0.02)
                        .with_tip(0.1, 0.001)
                        .with_friction(0.2)
                        .passive(),
                    Link::flexible(modal(0.8, 0.6, 6.0, 3, 0.03))
                        .with_joint_inertia(0.02 * s)
                        .with_tip(0.15, 0.002)
                        .with_friction(0.2),
                ],
                [1.5, -9.81],
            )
            .unwrap(),
        ),
        (
            "rigid then flexible, no end payload",
            PlanarChain::new(
                vec![
                    Link::rigid(0.5, 0.4, 0.2 * s, 0.01).with_tip(0.05, 0.0),
                    Link::flexible(modal(0.9, 0.7 * s, 8.0, 3, 0.0)).with_joint_inertia(0.01),
                ],
                [-2.0, 0.0],
            )
            .unwrap(),
        ),
    ]
}

/// A PD of every actuated joint towards 0.5 rad (gains `kp`, `kd`), with a term on the first
/// modal coordinate if there is one, wrapping of the joint errors, and a torque limit.
pub fn joint_pd(model: &impl Mechanism, joints: &[usize], wrap: bool, limit: f64) -> StateFeedback {
    let (nq, nx, nu) = (model.nq(), model.nx(), joints.len());
    let mut gain = vec![0.0; nu * nx];
    let mut x_ref = vec![0.0; nx];
    let mut wrapped = vec![false; nx];
    for (r, &j) in joints.iter().enumerate() {
        gain[r * nx + j] = 8.0;
        gain[r * nx + nq + j] = 2.0;
        if nq > model.n_joints() {
            gain[r * nx + model.n_joints()] = -3.0;
        }
        x_ref[j] = 0.5;
        wrapped[j] = wrap;
    }
    StateFeedback::new(
        nx,
        nu,
        gain,
        x_ref,
        vec![0.1; nu],
        vec![-limit; nu],
        vec![limit; nu],
        wrapped,
    )
    .unwrap()
}

/// `n` states: joint angles within `+-angle` rad, modal coordinates within `+-modal` m, rates
/// within `+-rate`.
pub fn states(
    model: &impl Mechanism,
    n: usize,
    angle: f64,
    modal: f64,
    rate: f64,
    seed: u64,
) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    let (nq, joints) = (model.nq(), model.n_joints());
    (0..n * 2 * nq)
        .map(|k| match k % (2 * nq) {
            i if i < joints => rng.uniform(-angle, angle),
            i if i < nq => rng.uniform(-modal, modal),
            _ => rng.uniform(-rate, rate),
        })
        .collect()
}

#[test]
fn chain_lanes_equal_scalar_for_every_batch_size_and_thread_count() {
    let cfg = RolloutConfig::new(0.0005, 120, IntegratorKind::Rk4);
    for (name, chain) in chains(1.0) {
        let ctrl = joint_pd(&chain, chain.actuated_joints(), false, f64::INFINITY);
        for n in (1..=9).chain([17]) {
            let x0 = states(&chain, n, 1.0, 0.01, 0.5, 100 + n as u64);
            let models = std::slice::from_ref(&chain);
            let slow = via_scalar(models, &ctrl, &x0, &cfg);
            // (The stiffened chain loses definiteness in one of these rollouts: its status is
            // compared like the others.)
            assert!(
                slow.st.iter().any(|s| s.code == StatusCode::Ok),
                "{name}: {:?}",
                slow.st
            );
            at_every_level(|level| {
                for threads in [Some(1), Some(2)] {
                    let fast = via_engine(models, &ctrl, &x0, &cfg, threads);
                    assert_identical(
                        &fast,
                        &slow,
                        &format!("{name}, N = {n}, {threads:?}, {level:?}"),
                    );
                }
            });
        }
    }
}

#[test]
fn chain_lanes_equal_scalar_with_per_rollout_models_strides_wrap_and_saturation() {
    let mut rng = SplitMix(7);
    let n = 11;
    for k in 0..chains(1.0).len() {
        // The same structure, other values: every rollout its own masses, stiffnesses, lengths.
        let models: Vec<PlanarChain> = (0..n)
            .map(|_| chains(rng.uniform(0.7, 1.3)).swap_remove(k).1)
            .collect();
        let name = chains(1.0)[k].0;
        let joints = models[0].actuated_joints().to_vec();
        let ctrl = joint_pd(&models[0], &joints, true, 2.0);
        let mut cfg = RolloutConfig::new(0.0005, 301, IntegratorKind::Rk4);
        cfg.control_every = 3;
        cfg.record_every = 7;
        let x0 = states(&models[0], n, 3.0, 0.01, 1.0, 200 + k as u64);
        let slow = via_scalar(&models, &ctrl, &x0, &cfg);
        assert!(
            slow.u.iter().any(|v| v.abs() == 2.0),
            "{name}: the torque limit never acted: the test needs it"
        );
        at_every_level(|level| {
            let fast = via_engine(&models, &ctrl, &x0, &cfg, None);
            assert_identical(
                &fast,
                &slow,
                &format!("{name}, per-rollout models, {level:?}"),
            );
        });
        cfg.record_every = 0;
        let slow = via_scalar(&models, &ctrl, &x0, &cfg);
        at_every_level(|level| {
            let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(2));
            assert_identical(&fast, &slow, &format!("{name}, summary mode, {level:?}"));
        });
    }
}

#[test]
fn chain_lanes_flag_failures_like_scalar() {
    // One stiffened flexible link: a tight state bound that some rollouts leave part-way
    // (diverged), rates so large that the bias overflows (non-finite, at the first step), and a
    // deflection of the last mode so large that the mass matrix is indefinite (model error),
    // beside rollouts that run to the end.
    let chain = PlanarChain::with_centrifugal_stiffening(
        vec![Link::flexible(modal(1.0, 1.0, 10.0, 3, 0.01))
            .with_joint_inertia(0.1)
            .with_tip(0.1, 0.0)],
        [0.0, 0.0],
    )
    .unwrap();
    let ctrl = joint_pd(&chain, chain.actuated_joints(), false, f64::INFINITY);
    let mut cfg = RolloutConfig::new(0.0005, 300, IntegratorKind::Rk4);
    cfg.state_bound = 2.0;
    cfg.record_every = 3;
    let mut x0 = states(&chain, 10, 1.0, 0.01, 0.5, 9);
    let nx = chain.nx();
    for i in [2, 7] {
        x0[i * nx + 3] = 30.0;
    }
    x0[4 * nx + 4] = 1e200;
    x0[5 * nx] = 1.9;
    x0[5 * nx + 4] = 1.9;
    let models = std::slice::from_ref(&chain);
    let slow = via_scalar(models, &ctrl, &x0, &cfg);
    let has = |code| slow.st.iter().any(|s| s.code == code);
    assert!(has(StatusCode::ModelError), "{:?}", slow.st);
    assert!(has(StatusCode::NonFinite), "{:?}", slow.st);
    assert!(has(StatusCode::Diverged), "{:?}", slow.st);
    assert!(has(StatusCode::Ok), "{:?}", slow.st);
    at_every_level(|level| {
        for threads in [Some(1), Some(2)] {
            let fast = via_engine(models, &ctrl, &x0, &cfg, threads);
            // NaN records compare by bits too (the poisoning is the same NaN).
            assert_identical(&fast, &slow, &format!("failures, {threads:?}, {level:?}"));
        }
    });
}
