//! A population of saturated state feedbacks or MLPs (a tuning generation) on the SIMD lane
//! path against the scalar engine (`Population` member by member, rollout by rollout), bit for
//! bit:
//! records, inputs, final states and statuses, for members spanning lane groups unevenly,
//! inner and outer limits that overlap, nest or are disjoint, per-rollout models, angle
//! wrapping, strides, thread counts, a chunk of a larger study, and rollouts that fail
//! part-way, at every SIMD level the CPU has.

use crate::lanes_harness::{assert_identical, at_every_level, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::control::mlp::{Activation, OutputMap};
use flexcore::control::population::Population;
use flexcore::control::{Controller, Mlp, Saturated, StateFeedback};
use flexcore::integrate::IntegratorKind;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{RolloutConfig, StatusCode};
use std::f64::consts::PI;
use std::sync::Arc;

fn link(p: FlexibleLinkParams) -> FlexibleLink {
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(
            2,
            BoundaryCondition::ClampedMass {
                mass: p.tip_mass,
                inertia: p.tip_inertia,
            },
            0.01,
        )
        .unwrap();
    FlexibleLink::new(md, p).unwrap()
}

fn plants(n: usize, seed: u64) -> Vec<FlexibleLink> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| {
            link(FlexibleLinkParams {
                hub_inertia: rng.uniform(0.05, 0.2),
                tip_mass: rng.uniform(0.0, 0.2),
                gravity: [0.0, 0.0],
                hub_friction: rng.uniform(0.0, 0.1),
                ..Default::default()
            })
        })
        .collect()
}

/// Member `j`'s law: a random hub PD with modal terms towards 0.5 rad, its own limits, under
/// an outer saturation whose interval overlaps, contains, lies inside or touches the inner one
/// (`j % 4`), so every case of folding two clamps into one is exercised.
fn member(j: usize, nx: usize, wrap: &[bool], rng: &mut SplitMix) -> Arc<dyn Controller> {
    let gain: Vec<f64> = (0..nx)
        .map(|i| rng.uniform(0.2, 3.0) / (1 + i % 3) as f64)
        .collect();
    let mut x_ref = vec![0.0; nx];
    x_ref[0] = 0.5;
    let (inner, outer) = match j % 4 {
        0 => ((-1.0, 2.0), (-1.5, 0.8)),
        1 => ((-0.6, 0.6), (-5.0, 5.0)),
        2 => ((f64::NEG_INFINITY, f64::INFINITY), (-0.4, 0.7)),
        _ => ((-0.3, 0.25), (0.25, 0.9)),
    };
    let law = StateFeedback::new(
        nx,
        1,
        gain,
        x_ref,
        vec![rng.uniform(-0.05, 0.05)],
        vec![inner.0],
        vec![inner.1],
        wrap.to_vec(),
    )
    .unwrap();
    Arc::new(Saturated::new(Arc::new(law), vec![outer.0], vec![outer.1]).unwrap())
}

fn population(n_members: usize, per: usize, nx: usize, wrap: &[bool], seed: u64) -> Population {
    let mut rng = SplitMix(seed);
    let members = (0..n_members)
        .map(|j| member(j, nx, wrap, &mut rng))
        .collect();
    Population::new(members, per).unwrap()
}

fn link_states(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    (0..n * 6)
        .map(|k| match k % 6 {
            0 => rng.uniform(-0.3, 0.3),
            1 | 2 => rng.uniform(-0.01, 0.01),
            _ => rng.uniform(-0.2, 0.2),
        })
        .collect()
}

#[test]
fn population_lanes_equal_scalar_for_uneven_members_and_thread_counts() {
    let cfg = RolloutConfig::new(0.002, 300, IntegratorKind::Rk4);
    let wrap = [false; 6];
    // Members of 1, 3 and 5 rollouts: groups of 4 or 16 lanes hold several members.
    for (n_members, per) in [(1, 1), (5, 1), (3, 3), (4, 5), (2, 9)] {
        let n = n_members * per;
        let ctrl = population(n_members, per, 6, &wrap, n as u64);
        let models = plants(n, 7 + n as u64);
        let x0 = link_states(n, n as u64);
        let slow = via_scalar(&models, &ctrl, &x0, &cfg);
        assert!(
            slow.u.iter().any(|&v| v == 0.8 || v == 0.25),
            "no outer limit acted: the test needs it"
        );
        at_every_level(|level| {
            for threads in [Some(1), Some(2), None] {
                let fast = via_engine(&models, &ctrl, &x0, &cfg, threads);
                let what = format!("{n_members} x {per}, {threads:?}, {level:?}");
                assert_identical(&fast, &slow, &what);
            }
        });
    }
}

#[test]
fn population_lanes_equal_scalar_with_strides_and_one_shared_model() {
    let mut cfg = RolloutConfig::new(0.001, 601, IntegratorKind::Rk4);
    cfg.control_every = 3;
    cfg.record_every = 7;
    let ctrl = population(6, 2, 6, &[false; 6], 3);
    let model = plants(1, 5);
    let x0 = link_states(12, 11);
    let slow = via_scalar(&model, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&model, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("strided, {level:?}"));
    });
    cfg.record_every = 0;
    let slow = via_scalar(&model, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&model, &ctrl, &x0, &cfg, Some(1));
        assert_identical(&fast, &slow, &format!("summary mode, {level:?}"));
    });
}

#[test]
fn population_lanes_equal_scalar_on_a_chunk_of_a_study() {
    // Rows 0..10 of this batch are rollouts 7..17 of a 24-rollout study: rollout r runs member
    // r / 4, so the chunk starts inside member 1.
    let mut cfg = RolloutConfig::new(0.002, 200, IntegratorKind::Rk4);
    cfg.first_rollout = 7;
    cfg.study_rollouts = Some(24);
    let ctrl = population(6, 4, 6, &[false; 6], 21);
    let models = plants(10, 2);
    let x0 = link_states(10, 8);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("chunk from 7, {level:?}"));
    });
}

#[test]
fn population_lanes_equal_scalar_on_the_two_link_arm_with_wrapping() {
    let mut rng = SplitMix(4);
    let models: Vec<TwoLinkArm> = (0..15)
        .map(|_| {
            let mut p = TwoLinkParams::spong1995();
            p.m2 = rng.uniform(0.5, 2.0);
            p.b1 = rng.uniform(0.0, 0.2);
            TwoLinkArm::new(p).unwrap()
        })
        .collect();
    let wrap = [true, true, false, false];
    let members = (0..5)
        .map(|j| {
            let gain = vec![
                -200.0 * rng.uniform(0.8, 1.2),
                -80.0 * rng.uniform(0.8, 1.2),
                -60.0,
                -30.0,
            ];
            let law = StateFeedback::new(
                4,
                1,
                gain,
                vec![PI, 0.0, 0.0, 0.0],
                vec![0.0],
                vec![-8.0],
                vec![6.0 + j as f64],
                wrap.to_vec(),
            )
            .unwrap();
            Arc::new(Saturated::symmetric(Arc::new(law), 7.0).unwrap()) as Arc<dyn Controller>
        })
        .collect();
    let ctrl = Population::new(members, 3).unwrap();
    let x0: Vec<f64> = (0..15)
        .flat_map(|i| {
            // Some starts wound by a full turn: the wrapped error sees the same upright.
            let turns = if i % 3 == 0 { 2.0 * PI } else { 0.0 };
            [
                PI + turns + rng.uniform(-0.3, 0.3),
                rng.uniform(-0.3, 0.3),
                0.0,
                0.0,
            ]
        })
        .collect();
    let cfg = RolloutConfig::new(0.002, 400, IntegratorKind::Rk4);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("two-link population, {level:?}"));
    });
}

#[test]
fn population_lanes_flag_failures_like_scalar() {
    // A tight state bound that the members with an inverted gain leave part-way (diverged),
    // and a mass matrix made indefinite by a huge deflection on stiffened plants, beside
    // rollouts that run to the end.
    let stiffened = link(FlexibleLinkParams {
        hub_inertia: 0.1,
        tip_mass: 0.1,
        gravity: [0.0, 0.0],
        centrifugal_stiffening: true,
        ..Default::default()
    });
    let mut rng = SplitMix(17);
    let members = (0..4)
        .map(|j| {
            let sign = if j == 2 { -5.0 } else { 1.0 };
            let gain = (0..6).map(|_| sign * rng.uniform(1.0, 4.0)).collect();
            let law = StateFeedback::new(
                6,
                1,
                gain,
                vec![0.0; 6],
                vec![0.0],
                vec![-20.0],
                vec![20.0],
                vec![false; 6],
            )
            .unwrap();
            Arc::new(law) as Arc<dyn Controller>
        })
        .collect();
    let ctrl = Population::new(members, 3).unwrap();
    let mut cfg = RolloutConfig::new(0.001, 1000, IntegratorKind::Rk4);
    cfg.state_bound = 3.0;
    cfg.record_every = 3;
    let mut x0 = link_states(12, 9);
    for i in [1, 10] {
        x0[i * 6 + 2] = 30.0;
    }
    let models = vec![stiffened];
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    let has = |code| slow.st.iter().any(|s| s.code == code);
    assert!(has(StatusCode::ModelError), "{:?}", slow.st);
    assert!(has(StatusCode::Diverged), "{:?}", slow.st);
    assert!(has(StatusCode::Ok), "{:?}", slow.st);
    at_every_level(|level| {
        for threads in [Some(1), Some(2)] {
            let fast = via_engine(&models, &ctrl, &x0, &cfg, threads);
            assert_identical(&fast, &slow, &format!("failures, {threads:?}, {level:?}"));
        }
    });
}

/// Member `j`: a random `nx`-8-1 network (`activation` hidden, `output` last), its own input
/// normalisation, output scale and limit, under an outer saturation (`j % 3`: inside, around
/// or overlapping its own limit).
fn network(
    j: usize,
    nx: usize,
    (activation, output): (Activation, OutputMap),
    wrap: &[bool],
    rng: &mut SplitMix,
) -> Arc<dyn Controller> {
    let sizes = vec![nx, 8, 1];
    let n_weights = 8 * nx + 8 + 8 + 1;
    let weights = (0..n_weights).map(|_| rng.uniform(-1.5, 1.5)).collect();
    let mut mean = vec![0.0; nx];
    mean[0] = 0.5;
    let scale = (0..nx).map(|_| rng.uniform(0.3, 2.0)).collect();
    let own = [f64::INFINITY, 1.0, 0.6][j % 3];
    let net = Mlp::new(
        sizes,
        weights,
        activation,
        output,
        mean,
        scale,
        wrap.to_vec(),
        vec![rng.uniform(0.5, 3.0)],
        vec![own],
    )
    .unwrap();
    let outer = [(-0.7, 0.9), (-5.0, 5.0), (-0.4, 2.0)][j % 3];
    Arc::new(Saturated::new(Arc::new(net), vec![outer.0], vec![outer.1]).unwrap())
}

#[test]
fn mlp_population_lanes_equal_scalar_for_each_architecture_and_thread_count() {
    let cfg = RolloutConfig::new(0.002, 300, IntegratorKind::Rk4);
    let kinds = [
        (Activation::Tanh, OutputMap::Tanh),
        (Activation::Relu, OutputMap::Linear),
    ];
    for (k, kind) in kinds.into_iter().enumerate() {
        for (n_members, per) in [(1, 1), (5, 1), (3, 3), (4, 5)] {
            let n = n_members * per;
            let mut rng = SplitMix(100 + n as u64);
            let members = (0..n_members)
                .map(|j| network(j, 6, kind, &[false; 6], &mut rng))
                .collect();
            let ctrl = Population::new(members, per).unwrap();
            let models = plants(n, 3 + n as u64);
            let x0 = link_states(n, 50 + n as u64);
            let slow = via_scalar(&models, &ctrl, &x0, &cfg);
            assert!(slow.u.iter().all(|v| v.is_finite()));
            at_every_level(|level| {
                for threads in [Some(1), Some(2)] {
                    let fast = via_engine(&models, &ctrl, &x0, &cfg, threads);
                    let what = format!("MLP {k}, {n_members} x {per}, {threads:?}, {level:?}");
                    assert_identical(&fast, &slow, &what);
                }
            });
        }
    }
}

#[test]
fn mlp_population_lanes_equal_scalar_on_the_two_link_arm_with_wrapping_and_a_chunk() {
    let mut rng = SplitMix(8);
    let arm = TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    let wrap = [true, true, false, false];
    let members = (0..4)
        .map(|j| network(j, 4, (Activation::Tanh, OutputMap::Tanh), &wrap, &mut rng))
        .collect();
    let ctrl = Population::new(members, 4).unwrap();
    let mut cfg = RolloutConfig::new(0.002, 300, IntegratorKind::Rk4);
    cfg.control_every = 2;
    cfg.record_every = 3;
    cfg.first_rollout = 3;
    cfg.study_rollouts = Some(16);
    let x0: Vec<f64> = (0..13)
        .flat_map(|i| {
            let turns = if i % 2 == 0 { 2.0 * PI } else { 0.0 };
            [
                PI + turns + rng.uniform(-0.3, 0.3),
                rng.uniform(-0.3, 0.3),
                0.0,
                0.0,
            ]
        })
        .collect();
    let models = std::slice::from_ref(&arm);
    let slow = via_scalar(models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(models, &ctrl, &x0, &cfg, Some(2));
        assert_identical(&fast, &slow, &format!("two-link MLP population, {level:?}"));
    });
}
