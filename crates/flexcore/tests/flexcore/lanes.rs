//! The SIMD lane path (two-link arm, state feedback, RK4) against the scalar engine, bit for
//! bit: same records, inputs, final states and statuses, for every batch size around the lane
//! width, per-rollout models, angle wrapping, saturation, control and record strides, and
//! rollouts that fail part-way.

use crate::support::SplitMix;
use flexcore::control::{Controller, StateFeedback};
use flexcore::integrate::IntegratorKind;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{
    run_batch, run_one, BatchOutput, RolloutConfig, RolloutSlot, RolloutStatus, Stepper,
};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicUsize};

struct Batch {
    x: Vec<f64>,
    u: Vec<f64>,
    xf: Vec<f64>,
    st: Vec<RolloutStatus>,
}

fn via_engine(
    models: &[TwoLinkArm],
    ctrl: &StateFeedback,
    x0: &[f64],
    cfg: &RolloutConfig,
    threads: Option<usize>,
) -> Batch {
    let n = x0.len() / 4;
    let (t, nu) = (cfg.n_records(), ctrl.nu());
    let mut b = Batch {
        x: vec![0.0; n * t * 4],
        u: vec![0.0; n * t * nu],
        xf: vec![0.0; n * 4],
        st: vec![RolloutStatus::OK; n],
    };
    run_batch(
        models,
        ctrl,
        x0,
        cfg,
        BatchOutput {
            x: &mut b.x,
            u: &mut b.u,
            x_final: &mut b.xf,
            status: &mut b.st,
        },
        threads,
        &AtomicBool::new(false),
        &AtomicUsize::new(0),
    )
    .unwrap();
    b
}

/// The scalar reference: `run_one` rollout by rollout.
fn via_scalar(
    models: &[TwoLinkArm],
    ctrl: &StateFeedback,
    x0: &[f64],
    cfg: &RolloutConfig,
) -> Batch {
    let n = x0.len() / 4;
    let (t, nu) = (cfg.n_records(), ctrl.nu());
    let mut b = Batch {
        x: vec![0.0; n * t * 4],
        u: vec![0.0; n * t * nu],
        xf: vec![0.0; n * 4],
        st: vec![RolloutStatus::OK; n],
    };
    let mut inst = ctrl.instance();
    for i in 0..n {
        let model = &models[if models.len() == 1 { 0 } else { i }];
        let mut stepper = Stepper::new(model, cfg.integrator);
        let (mut x, mut u, mut scratch) = (vec![0.0; 4], vec![0.0; nu], vec![0.0; 4]);
        let slot = RolloutSlot {
            x: &mut b.x[i * t * 4..(i + 1) * t * 4],
            u: &mut b.u[i * t * nu..(i + 1) * t * nu],
            x_final: &mut b.xf[i * 4..(i + 1) * 4],
            status: &mut b.st[i],
            y: &mut [],
        };
        run_one(
            &mut stepper,
            inst.as_mut(),
            cfg,
            i,
            &x0[i * 4..i * 4 + 4],
            slot,
            &mut x,
            &mut u,
            &mut scratch,
            &AtomicBool::new(false),
        );
    }
    b
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

fn assert_identical(a: &Batch, b: &Batch, what: &str) {
    assert_eq!(a.st, b.st, "{what}: statuses");
    assert!(same_bits(&a.x, &b.x), "{what}: records differ");
    assert!(same_bits(&a.u, &b.u), "{what}: inputs differ");
    assert!(same_bits(&a.xf, &b.xf), "{what}: final states differ");
}

fn lqr() -> StateFeedback {
    let gain = vec![-1603.62265789, -801.82695089, -561.28164764, -320.70926785];
    let inf = f64::INFINITY;
    StateFeedback::new(
        4,
        1,
        gain,
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.0],
        vec![-inf],
        vec![inf],
        vec![false; 4],
    )
    .unwrap()
}

fn states(n: usize, amplitude: f64, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    (0..n)
        .flat_map(|_| {
            [
                PI + rng.uniform(-amplitude, amplitude),
                rng.uniform(-amplitude, amplitude),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
            ]
        })
        .collect()
}

#[test]
fn lanes_equal_scalar_for_every_batch_size() {
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = lqr();
    let cfg = RolloutConfig::new(0.002, 400, IntegratorKind::Rk4);
    for n in [1, 2, 3, 4, 5, 7, 8, 9, 17] {
        let x0 = states(n, 0.05, n as u64);
        let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(2));
        let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
        assert_identical(&fast, &slow, &format!("N = {n}"));
    }
}

#[test]
fn lanes_equal_scalar_with_strides_wrap_saturation_and_per_rollout_models() {
    let mut rng = SplitMix(9);
    let models: Vec<TwoLinkArm> = (0..11)
        .map(|_| {
            let mut p = TwoLinkParams::spong1995();
            p.m2 = rng.uniform(0.5, 2.0);
            p.b1 = rng.uniform(0.0, 0.2);
            p.gravity = [rng.uniform(-1.0, 1.0), -9.8];
            TwoLinkArm::new(p).unwrap()
        })
        .collect();
    let ctrl = StateFeedback::new(
        4,
        1,
        vec![-200.0, -80.0, -60.0, -30.0],
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.5],
        vec![-8.0],
        vec![6.0],
        vec![true, true, false, false],
    )
    .unwrap();
    let mut cfg = RolloutConfig::new(0.004, 301, IntegratorKind::Rk4);
    cfg.control_every = 3;
    cfg.record_every = 7;
    // Some of these fall and wind around: wrapping and saturation both act.
    let x0 = states(11, 0.6, 3);
    let fast = via_engine(&models, &ctrl, &x0, &cfg, None);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    assert_identical(
        &fast,
        &slow,
        "strided, wrapped, saturated, per-rollout models",
    );
    cfg.record_every = 0;
    let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(1));
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    assert_identical(&fast, &slow, "summary mode");
}

#[test]
fn lanes_flag_failures_like_scalar() {
    // Without the LQR's saturation some rollouts leave a tight state bound part-way.
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = lqr();
    let mut cfg = RolloutConfig::new(0.002, 500, IntegratorKind::Rk4);
    cfg.state_bound = 4.0;
    let x0 = states(10, 0.4, 5);
    let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(2));
    let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
    assert!(
        fast.st
            .iter()
            .any(|s| s.code != flexcore::rollout::StatusCode::Ok),
        "no rollout failed: the test needs some"
    );
    assert!(
        fast.st
            .iter()
            .any(|s| s.code == flexcore::rollout::StatusCode::Ok),
        "all failed: the test needs some to survive"
    );
    // NaN records compare by bits too (the poisoning is the same NaN).
    assert_identical(&fast, &slow, "failures");
}

#[test]
fn fully_actuated_two_inputs() {
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    let arm = TwoLinkArm::new(p).unwrap();
    let inf = f64::INFINITY;
    let ctrl = StateFeedback::new(
        4,
        2,
        vec![30.0, 5.0, 8.0, 1.0, 4.0, 20.0, 1.0, 6.0],
        vec![0.5, -0.3, 0.0, 0.0],
        vec![0.0, 0.0],
        vec![-inf; 2],
        vec![inf; 2],
        vec![false; 4],
    )
    .unwrap();
    let cfg = RolloutConfig::new(0.002, 300, IntegratorKind::Rk4);
    let x0 = states(6, 0.3, 8);
    let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, None);
    let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
    assert_identical(&fast, &slow, "two inputs");
}
