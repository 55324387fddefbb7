//! The persistent [`Simulator`]: a step allocates nothing once it is built (every integrator,
//! with outputs), and `T` steps equal [`run_batch`] with the same open-loop inputs bit for bit,
//! given or from the controller's own instances (the Python tests compare it with `fa.rollout`
//! more widely).

use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::control::{Controller, OpenLoop};
use flexcore::integrate::{DopriOptions, IntegratorKind};
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::rollout::{
    run_batch, BatchOutput, OutputSet, RolloutConfig, RolloutStatus, Simulator,
};
use flexcore::Mechanism;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::Arc;

use crate::support::allocations;

fn link() -> FlexibleLink {
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(2, BoundaryCondition::ClampedFree, 0.02)
        .unwrap();
    let params = FlexibleLinkParams {
        hub_inertia: 0.1,
        tip_mass: 0.1,
        ..Default::default()
    };
    FlexibleLink::new(md, params).unwrap()
}

const KINDS: [IntegratorKind; 5] = [
    IntegratorKind::Euler,
    IntegratorKind::SemiImplicitEuler,
    IntegratorKind::Rk4,
    IntegratorKind::DormandPrince(DopriOptions {
        rtol: 1e-8,
        atol: 1e-10,
        max_steps: 100_000,
    }),
    IntegratorKind::Rosenbrock,
];

/// The batch engine's final states and statuses of `x0 (N, nx)` under `controller` on one
/// thread, nothing recorded: the reference a simulator's steps must reproduce.
fn batch_final_states<M: Mechanism>(
    models: &[M],
    controller: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
) -> (Vec<f64>, Vec<RolloutStatus>) {
    let nx = models[0].nx();
    let n = x0.len() / nx;
    let mut x_final = vec![0.0; n * nx];
    let mut status = vec![RolloutStatus::OK; n];
    run_batch(
        models,
        controller,
        x0,
        cfg,
        BatchOutput {
            x: &mut [],
            u: &mut [],
            x_final: &mut x_final,
            status: &mut status,
        },
        Some(1),
        &AtomicBool::new(false),
        &AtomicUsize::new(0),
    )
    .unwrap();
    (x_final, status)
}

#[test]
fn a_step_allocates_nothing_and_equals_the_batch_engine() {
    let model = link();
    let (n, nx, t, every) = (3, model.nx(), 12, 4);
    let x0: Vec<f64> = (0..n * nx).map(|i| 0.05 * (i % 5) as f64 - 0.1).collect();
    let u: Vec<f64> = (0..n * t).map(|k| (k as f64 * 0.7).sin()).collect();
    for kind in KINDS {
        let mut cfg = RolloutConfig::new(0.002, t * every, kind);
        cfg.control_every = every;
        cfg.record_every = 0;
        let models = vec![model.clone()];
        let outputs = OutputSet::new(&["tip_position", "energy"], &models).unwrap();
        let ny = outputs.ny();
        let mut sim = Simulator::new(models.clone(), 1, &x0, cfg, outputs).unwrap();
        let (mut x, mut y) = (vec![0.0; n * nx], vec![0.0; n * ny]);
        sim.reset(&mut x, &x0, None, &mut y, None).unwrap();
        let mut u_k = vec![0.0; n];
        let before = allocations();
        for k in 0..t {
            for i in 0..n {
                u_k[i] = u[i * t + k];
            }
            sim.step(&mut x, &u_k, &mut y, false);
        }
        assert_eq!(allocations() - before, 0, "{kind:?}");

        let open_loop = OpenLoop::new(nx, 1, n, t, Arc::from(u.clone())).unwrap();
        let (x_final, _) = batch_final_states(&models, &open_loop, &x0, &cfg);
        assert_eq!(x, x_final, "{kind:?}");
        assert!((0..n).all(|i| sim.status(i) == RolloutStatus::OK));

        // The same inputs from the controller itself, one instance per rollout.
        let mut instances: Vec<_> = (0..n).map(|_| open_loop.instance()).collect();
        sim.reset(&mut x, &x0, None, &mut y, Some(&mut instances))
            .unwrap();
        let before = allocations();
        for _ in 0..t {
            sim.step_controlled(&mut x, &mut instances, &mut y, false);
        }
        assert_eq!(allocations() - before, 0, "{kind:?}");
        assert_eq!(x, x_final, "{kind:?}");
    }
}

/// `T` lane-path steps on a thread team of 1, 2 or 3 (the calling thread and its helpers
/// taking lane groups in whatever order they claim them) equal the batch engine's rollouts bit
/// for bit, statuses included: a group's work depends only on its index. One rollout starts
/// beyond the state bound, so a failure lands in a chunk that either thread may run (a NaN
/// input, which `OpenLoop` refuses, is covered by the lane tests' serial and pool paths).
#[test]
fn a_thread_team_steps_the_batch_engines_bits_for_any_thread_count() {
    use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
    let arm = TwoLinkArm::new(TwoLinkParams::gymnasium_acrobot()).unwrap();
    let t = 6;
    for n in [1usize, 7, 64, 1024] {
        let mut x0: Vec<f64> = (0..n * 4)
            .map(|k| 0.3 * ((k * 7919 % 23) as f64 / 23.0 - 0.5))
            .collect();
        let u: Vec<f64> = (0..n * t).map(|k| (k as f64 * 0.37).sin()).collect();
        if n > 1 {
            x0[(n - 1) * 4 + 2] = 20.0;
        }
        let mut cfg = RolloutConfig::new(0.05, t * 4, IntegratorKind::Rk4);
        cfg.control_every = 4;
        cfg.record_every = 0;
        cfg.state_bound = 15.0;
        let models = vec![arm.clone()];
        let open_loop = OpenLoop::new(4, 1, n, t, Arc::from(u.clone())).unwrap();
        let (x_final, status) = batch_final_states(&models, &open_loop, &x0, &cfg);
        for threads in [1, 2, 3] {
            let mut sim = Simulator::new(models.clone(), 1, &x0, cfg, OutputSet::none()).unwrap();
            sim.use_threads(threads).unwrap();
            let lanes = n >= 4;
            assert_eq!(sim.uses_lanes(), lanes, "N = {n}");
            let want_team = (lanes && threads > 1).then_some(threads);
            assert_eq!(
                sim.team_threads(),
                want_team,
                "N = {n}, threads = {threads}"
            );
            let mut x = vec![0.0; n * 4];
            sim.reset(&mut x, &x0, None, &mut [], None).unwrap();
            let mut u_k = vec![0.0; n];
            for k in 0..t {
                for i in 0..n {
                    u_k[i] = u[i * t + k];
                }
                sim.step(&mut x, &u_k, &mut [], true);
            }
            let what = format!("N = {n}, threads = {threads}");
            let same = x
                .iter()
                .zip(&x_final)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{what}: states differ");
            for (i, want) in status.iter().enumerate() {
                assert_eq!(sim.status(i), *want, "{what}: status {i}");
            }
            if n > 1 {
                assert_ne!(status[n - 1], RolloutStatus::OK, "{what}: the bound");
            }
        }
    }
}

#[test]
fn use_threads_names_a_bad_thread_count() {
    use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
    let arm = TwoLinkArm::new(TwoLinkParams::gymnasium_acrobot()).unwrap();
    let cfg = RolloutConfig::new(0.05, 1, IntegratorKind::Rk4);
    let mut sim = Simulator::new(vec![arm], 1, &[0.0; 16], cfg, OutputSet::none()).unwrap();
    for bad in [0, 1 << 20] {
        let e = sim.use_threads(bad).unwrap_err().to_string();
        assert!(e.contains("threads") && e.contains(&bad.to_string()), "{e}");
    }
}
