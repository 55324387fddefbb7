//! Cost of one `Simulator::step` of gymnasium's Acrobot (RK4 over one 0.2 s step, given
//! inputs) without Python in the way, per environment-step, side by side in one run: on the
//! calling thread alone, handed to a rayon pool of `threads` workers (the calling thread
//! waits), and on the simulator's own team of `threads` (the calling thread steps lane groups
//! alongside `threads - 1` helpers, `Simulator::use_threads`). The three are interleaved
//! `rounds` times and the best of each is printed, so a loaded machine slows them alike.
//! `cargo run --release -p flexcore --example step_rate [N] [calls] [threads] [rounds]`; run it
//! under `perf stat -e task-clock` (or callgrind) for a count that does not depend on the
//! machine's load. A benchmark, not a test: nothing is asserted.

use flexcore::integrate::IntegratorKind;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{thread_pool, OutputSet, RolloutConfig, Simulator};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1024);
    let calls: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let rounds: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(3);
    let arm = TwoLinkArm::new(TwoLinkParams::gymnasium_acrobot()).expect("valid preset");
    let x0: Vec<f64> = (0..n * 4)
        .map(|k| 0.1 * ((k * 7919 % 13) as f64 / 13.0 - 0.5))
        .collect();
    let cfg = RolloutConfig::new(0.2, 1, IntegratorKind::Rk4);
    // Alternating torques keep the arms near the hanging position (no failures).
    let u: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let build = || {
        Simulator::new(vec![arm.clone()], 1, &x0, cfg, OutputSet::none()).expect("valid simulator")
    };
    let (mut serial, mut pooled, mut teamed) = (build(), build(), build());
    teamed.use_threads(threads).expect("a thread team");
    let pool = thread_pool(threads).expect("a thread pool");
    let (mut xs, mut xp, mut xt) = (x0.clone(), x0.clone(), x0.clone());
    let mut y = Vec::new();
    let mut best = [f64::INFINITY; 3];
    for _ in 0..rounds {
        let start = Instant::now();
        for _ in 0..calls {
            serial.step(&mut xs, &u, &mut y, false);
        }
        best[0] = best[0].min(start.elapsed().as_secs_f64());
        let start = Instant::now();
        for _ in 0..calls {
            pool.install(|| pooled.step(&mut xp, &u, &mut y, true));
        }
        best[1] = best[1].min(start.elapsed().as_secs_f64());
        let start = Instant::now();
        for _ in 0..calls {
            teamed.step(&mut xt, &u, &mut y, true);
        }
        best[2] = best[2].min(start.elapsed().as_secs_f64());
    }
    assert!(xs == xp && xs == xt, "the three ways give the same bits");
    println!(
        "N = {n}, threads = {threads}, lanes = {}, best of {rounds} x {calls} calls (wall):",
        serial.uses_lanes()
    );
    for (name, seconds) in ["calling thread alone", "rayon pool", "simulator's team"]
        .iter()
        .zip(best)
    {
        let per_call = seconds / calls as f64 * 1e6;
        println!(
            "  {name:22} {per_call:9.2} us per call {:8.4} us per env-step  {:5.2}x alone",
            per_call / n as f64,
            best[0] / seconds
        );
    }
}
