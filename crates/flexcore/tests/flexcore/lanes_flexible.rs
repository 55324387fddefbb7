//! The SIMD lane path of the single flexible link (state feedback, RK4) against the scalar
//! engine, bit for bit: same records, inputs, final states and statuses, for batch sizes around
//! the lane width, mode counts with and without an unrolled kernel, per-rollout models, angle
//! wrapping, saturation, control and record strides, thread counts, and rollouts that fail
//! part-way (diverged, and a mass matrix that loses definiteness), at every SIMD level the
//! CPU has (baseline, AVX2, AVX-512).

use crate::lanes_harness::{assert_identical, at_every_level, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::control::StateFeedback;
use flexcore::integrate::IntegratorKind;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::rollout::{RolloutConfig, StatusCode};

fn link(modes: usize, p: FlexibleLinkParams) -> FlexibleLink {
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(
            modes,
            BoundaryCondition::ClampedMass {
                mass: p.tip_mass,
                inertia: p.tip_inertia,
            },
            0.01,
        )
        .unwrap();
    FlexibleLink::new(md, p).unwrap()
}

fn classic(modes: usize) -> FlexibleLink {
    link(
        modes,
        FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            gravity: [0.0, 0.0],
            ..Default::default()
        },
    )
}

/// Hub PD towards 0.5 rad (the benchmark's law), optionally with a modal term, wrapping and
/// saturation.
fn pd(nq: usize, wrap: bool, limit: f64) -> StateFeedback {
    let nx = 2 * nq;
    let mut gain = vec![0.0; nx];
    gain[0] = 2.0;
    gain[nq] = 0.5;
    if nq > 1 {
        gain[1] = -3.0;
    }
    let mut x_ref = vec![0.0; nx];
    x_ref[0] = 0.5;
    let mut wrapped = vec![false; nx];
    wrapped[0] = wrap;
    StateFeedback::new(
        nx,
        1,
        gain,
        x_ref,
        vec![0.1],
        vec![-limit],
        vec![limit],
        wrapped,
    )
    .unwrap()
}

fn states(n: usize, nq: usize, hub: f64, modal: f64, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    (0..n)
        .flat_map(|_| {
            (0..2 * nq)
                .map(|i| match i {
                    0 => rng.uniform(-hub, hub),
                    i if i < nq => rng.uniform(-modal, modal) / i as f64,
                    _ => rng.uniform(-0.5, 0.5),
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn lanes_equal_scalar_for_every_batch_size_and_mode_count() {
    let cfg = RolloutConfig::new(0.0005, 300, IntegratorKind::Rk4);
    for modes in [1, 3, 8, 10] {
        let model = classic(modes);
        let ctrl = pd(modes + 1, false, f64::INFINITY);
        for n in [1, 3, 4, 5, 9, 17] {
            let x0 = states(n, modes + 1, 0.3, 0.01, (10 * modes + n) as u64);
            let slow = via_scalar(std::slice::from_ref(&model), &ctrl, &x0, &cfg);
            at_every_level(|level| {
                for threads in [Some(1), Some(2)] {
                    let fast = via_engine(std::slice::from_ref(&model), &ctrl, &x0, &cfg, threads);
                    assert_identical(
                        &fast,
                        &slow,
                        &format!("{modes} modes, N = {n}, {threads:?}, {level:?}"),
                    );
                }
            });
        }
    }
}

#[test]
fn lanes_equal_scalar_with_strides_wrap_saturation_and_per_rollout_models() {
    let mut rng = SplitMix(31);
    let models: Vec<FlexibleLink> = (0..11)
        .map(|i| {
            let mut p = FlexibleLinkParams {
                hub_inertia: rng.uniform(0.05, 0.2),
                tip_mass: rng.uniform(0.0, 0.2),
                tip_inertia: rng.uniform(0.0, 0.003),
                gravity: [rng.uniform(-1.0, 1.0), -9.81],
                hub_friction: rng.uniform(0.0, 0.1),
                ..Default::default()
            };
            p.centrifugal_stiffening = i % 2 == 0;
            link(4, p)
        })
        .collect();
    // Large hub swings under gravity: the wrapped error and the torque limit both act.
    let ctrl = pd(5, true, 1.5);
    let mut cfg = RolloutConfig::new(0.0005, 601, IntegratorKind::Rk4);
    cfg.control_every = 3;
    cfg.record_every = 7;
    let x0 = states(11, 5, 3.0, 0.02, 4);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    assert!(
        slow.u.iter().any(|v| v.abs() == 1.5),
        "the torque limit never acted: the test needs it"
    );
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, None);
        assert_identical(
            &fast,
            &slow,
            &format!("strided, wrapped, saturated, per-rollout models, {level:?}"),
        );
    });
    cfg.record_every = 0;
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("summary mode, {level:?}"));
    });
}

#[test]
fn lanes_flag_failures_like_scalar() {
    // A tight state bound that some rollouts leave part-way (diverged), and stiffened models
    // started with a third-mode deflection so large that the mass matrix is indefinite
    // (model error at the first step), beside rollouts that run to the end.
    let model = link(
        3,
        FlexibleLinkParams {
            hub_inertia: 0.1,
            tip_mass: 0.1,
            gravity: [0.0, 0.0],
            centrifugal_stiffening: true,
            ..Default::default()
        },
    );
    let ctrl = pd(4, false, f64::INFINITY);
    let mut cfg = RolloutConfig::new(0.0005, 400, IntegratorKind::Rk4);
    cfg.state_bound = 2.0;
    cfg.record_every = 3;
    let mut x0 = states(10, 4, 1.0, 0.01, 6);
    for i in [2, 7] {
        x0[i * 8 + 3] = 30.0;
    }
    x0[5 * 8 + 4] = 1.9;
    x0[5 * 8] = 1.9;
    let slow = via_scalar(std::slice::from_ref(&model), &ctrl, &x0, &cfg);
    let has = |code| slow.st.iter().any(|s| s.code == code);
    assert!(has(StatusCode::ModelError), "{:?}", slow.st);
    assert!(has(StatusCode::Diverged), "{:?}", slow.st);
    assert!(has(StatusCode::Ok), "{:?}", slow.st);
    at_every_level(|level| {
        let fast = via_engine(std::slice::from_ref(&model), &ctrl, &x0, &cfg, Some(2));
        // NaN records compare by bits too (the poisoning is the same NaN).
        assert_identical(&fast, &slow, &format!("failures, {level:?}"));
    });
}
