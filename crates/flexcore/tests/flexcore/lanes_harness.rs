//! The harness of the lane-path tests (`lanes.rs`, `lanes_flexible.rs`, `lanes_chain.rs`,
//! `lanes_flexible_joint.rs`, `lanes_population.rs`): a batch through the
//! engine (which takes the lane path where it applies), the same batch through the scalar
//! reference `run_one` rollout by rollout, a bit-for-bit comparison, and a loop over the SIMD
//! levels this CPU has.

use flexcore::control::Controller;
use flexcore::rollout::{
    run_batch, run_one, BatchOutput, RolloutConfig, RolloutSlot, RolloutStatus, Stepper,
};
use flexcore::simd::{self, Level};
use flexcore::Mechanism;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::Mutex;

/// Serialises the tests that pick a level (the level is process-wide, and every batch in a
/// lane test may take the lane path).
static LEVEL_LOCK: Mutex<()> = Mutex::new(());

/// Runs `check` once at every level this CPU has (the engine reads the level per batch), then
/// restores the best level.
pub fn at_every_level(mut check: impl FnMut(Level)) {
    let _guard = LEVEL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let best = simd::detected();
    for level in [Level::Baseline, Level::Avx2, Level::Avx512] {
        if level <= best {
            assert_eq!(simd::set_level(level), level);
            check(level);
        }
    }
    simd::set_level(best);
}

/// A batch's results: records `x (N, T, nx)`, `u (N, T, nu)`, final states, statuses.
pub struct Batch {
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub xf: Vec<f64>,
    pub st: Vec<RolloutStatus>,
}

impl Batch {
    fn new(n: usize, t: usize, nx: usize, nu: usize) -> Self {
        Self {
            x: vec![0.0; n * t * nx],
            u: vec![0.0; n * t * nu],
            xf: vec![0.0; n * nx],
            st: vec![RolloutStatus::OK; n],
        }
    }
}

/// The batch through `run_batch` (the lane path where it applies).
pub fn via_engine<M: Mechanism>(
    models: &[M],
    ctrl: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
    threads: Option<usize>,
) -> Batch {
    let nx = models[0].nx();
    let mut b = Batch::new(x0.len() / nx, cfg.n_records(), nx, ctrl.nu());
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
pub fn via_scalar<M: Mechanism>(
    models: &[M],
    ctrl: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
) -> Batch {
    let (nx, nu) = (models[0].nx(), ctrl.nu());
    let (n, t) = (x0.len() / nx, cfg.n_records());
    let mut b = Batch::new(n, t, nx, nu);
    let mut inst = ctrl.instance();
    for i in 0..n {
        let model = &models[if models.len() == 1 { 0 } else { i }];
        let mut stepper = Stepper::new(model, cfg.integrator);
        let (mut x, mut u, mut scratch) = (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx]);
        let slot = RolloutSlot {
            x: &mut b.x[i * t * nx..(i + 1) * t * nx],
            u: &mut b.u[i * t * nu..(i + 1) * t * nu],
            x_final: &mut b.xf[i * nx..(i + 1) * nx],
            status: &mut b.st[i],
            y: &mut [],
        };
        run_one(
            &mut stepper,
            inst.as_mut(),
            cfg,
            i,
            &x0[i * nx..(i + 1) * nx],
            slot,
            &mut x,
            &mut u,
            &mut scratch,
            &AtomicBool::new(false),
        );
    }
    b
}

pub fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

/// Statuses equal and records, inputs and final states the same bits (NaN tails included).
pub fn assert_identical(a: &Batch, b: &Batch, what: &str) {
    assert_eq!(a.st, b.st, "{what}: statuses");
    assert!(same_bits(&a.x, &b.x), "{what}: records differ");
    assert!(same_bits(&a.u, &b.u), "{what}: inputs differ");
    assert!(same_bits(&a.xf, &b.xf), "{what}: final states differ");
}
