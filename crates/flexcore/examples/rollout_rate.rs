//! Steps per second of the batch engine on the seed Acrobot under LQR (RK4, dt = 2 ms, 2500
//! steps, every step recorded), without Python in the way. `cargo run --release -p flexcore
//! --example rollout_rate [N] [threads] [record_every] [levels]`: `record_every = 0` records
//! nothing (the kernel alone); `levels` runs every SIMD level the CPU has, interleaved in
//! rounds (`simd::set_level`), so their ratios come from one run. The record buffers are reused
//! across runs, so after the first run no page is faulted in. A benchmark, not a test: nothing is
//! asserted.

use flexcore::control::StateFeedback;
use flexcore::integrate::IntegratorKind;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{run_batch, BatchOutput, RolloutConfig, RolloutStatus};
use flexcore::simd::{self, Level};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1024);
    let threads: Option<usize> = args.next().and_then(|a| a.parse().ok());
    let record_every: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let all_levels = args.next().is_some_and(|a| a == "levels");
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).expect("valid preset");
    let gain = vec![-1603.62265789, -801.82695089, -561.28164764, -320.70926785];
    let inf = f64::INFINITY;
    let ctrl = StateFeedback::new(
        4,
        1,
        gain,
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.0],
        vec![-inf],
        vec![inf],
        vec![false; 4],
    )
    .expect("valid gains");
    let x0: Vec<f64> = (0..n)
        .flat_map(|i| [PI + 0.05 * ((i % 7) as f64 / 7.0 - 0.5), 0.02, 0.0, 0.0])
        .collect();
    let mut cfg = RolloutConfig::new(0.002, 2500, IntegratorKind::Rk4);
    cfg.record_every = record_every;
    let t = cfg.n_records();
    let mut x = vec![0.0; n * t * 4];
    let mut u = vec![0.0; n * t];
    let mut xf = vec![0.0; n * 4];
    let mut st = vec![RolloutStatus::OK; n];
    let levels: Vec<Level> = if all_levels {
        [Level::Baseline, Level::Avx2, Level::Avx512]
            .into_iter()
            .filter(|&l| l <= simd::detected())
            .collect()
    } else {
        vec![simd::level()]
    };
    let mut best = vec![f64::INFINITY; levels.len()];
    for _ in 0..5 {
        for (level, best) in levels.iter().zip(best.iter_mut()) {
            if all_levels {
                simd::set_level(*level);
            }
            let start = Instant::now();
            run_batch(
                std::slice::from_ref(&arm),
                &ctrl,
                &x0,
                &cfg,
                BatchOutput {
                    x: &mut x,
                    u: &mut u,
                    x_final: &mut xf,
                    status: &mut st,
                },
                threads,
                &AtomicBool::new(false),
                &AtomicUsize::new(0),
            )
            .expect("valid batch");
            *best = best.min(start.elapsed().as_secs_f64());
        }
    }
    for (level, best) in levels.iter().zip(best) {
        let rate = (n * cfg.steps) as f64 / best;
        println!(
            "N = {n}, threads = {threads:?}, record_every = {record_every}, level {}: {:.2} million \
             steps/s ({:.1} ns/step/thread)",
            level.name(),
            rate / 1e6,
            1e9 / rate
        );
    }
}
