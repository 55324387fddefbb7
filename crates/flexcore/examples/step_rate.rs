//! Cost of one `Simulator::step` of gymnasium's Acrobot (RK4 over one 0.2 s step, given
//! inputs) without Python in the way, per environment-step, serial and on the rayon pool.
//! `cargo run --release -p flexcore --example step_rate [N] [calls] [threads]`; run it under
//! `perf stat -e task-clock` (or callgrind) for a count that does not depend on the machine's
//! load. A benchmark, not a test: nothing is asserted.

use flexcore::integrate::IntegratorKind;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{thread_pool, OutputSet, RolloutConfig, Simulator};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1024);
    let calls: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let arm = TwoLinkArm::new(TwoLinkParams::gymnasium_acrobot()).expect("valid preset");
    let models = vec![arm];
    let x0: Vec<f64> = (0..n * 4)
        .map(|k| 0.1 * ((k * 7919 % 13) as f64 / 13.0 - 0.5))
        .collect();
    let cfg = RolloutConfig::new(0.2, 1, IntegratorKind::Rk4);
    let outputs = OutputSet::none();
    let mut sim = Simulator::new(models, 1, &x0, cfg, outputs).expect("valid simulator");
    let (mut x, mut y) = (x0.clone(), Vec::new());
    // Alternating torques keep the arms near the hanging position (no failures).
    let u: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let pool = thread_pool(threads).expect("a thread pool");
    let parallel = threads > 1;
    let start = Instant::now();
    pool.install(|| {
        for _ in 0..calls {
            sim.step(&mut x, &u, &mut y, parallel);
        }
    });
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    println!(
        "N = {n}, threads = {threads}, lanes = {}: {:.2} us per call, {:.4} us per env-step \
         (wall; x[0] = {:.3})",
        sim.uses_lanes(),
        per_call * 1e6,
        per_call * 1e6 / n as f64,
        x[0]
    );
}
