//! Computed torque on the fully actuated rigid two-link arm: the tracking error obeys
//! `e'' + Kd e' + Kp e = 0`.

use crate::support::{config, run};
use flexcore::control::{ComputedTorque, JointPd, Reference};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::StatusCode;
use nalgebra::DMatrix;

fn arm() -> TwoLinkArm {
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    TwoLinkArm::new(p).unwrap()
}

/// Maximum over the records of `|e_sim - e_exact|` where `e = q_r - q` and `e_exact` solves
/// `e'' + Kd e' + Kp e = 0` exactly (matrix exponential of the 2x2 companion matrix per joint).
fn max_error_deviation(dt: f64) -> f64 {
    let (kp, kd) = ([100.0, 64.0], [20.0, 12.0]); // joint 0 critically damped, joint 1 underdamped
    let reference = Reference::quintic(vec![0.0, 0.0], vec![1.2, -0.8], 0.2, 1.5).unwrap();
    let ctrl = ComputedTorque::new(arm(), reference.clone(), kp.to_vec(), kd.to_vec()).unwrap();
    let x0 = [0.05, -0.04, 0.3, -0.2];
    let t_end = 2.0;
    let steps = (t_end / dt).round() as usize;
    let record_every = steps / 200;
    let b = run(
        &arm(),
        &ctrl,
        &x0,
        &config(dt, steps, record_every, 1),
        Some(1),
    );
    assert_eq!(b.status[0].code, StatusCode::Ok);
    let (mut qr, mut qdr, mut qddr) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    reference.eval(0.0, &mut qr, &mut qdr, &mut qddr);
    let e0 = [qr[0] - x0[0], qr[1] - x0[1]];
    let ed0 = [qdr[0] - x0[2], qdr[1] - x0[3]];
    let mut worst: f64 = 0.0;
    for j in 0..b.t {
        let t = (j * record_every) as f64 * dt;
        let x = b.x_at(0, j);
        reference.eval(t, &mut qr, &mut qdr, &mut qddr);
        for i in 0..2 {
            let comp = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -kp[i], -kd[i]]) * t;
            let phi = comp.exp();
            let e_exact = phi[(0, 0)] * e0[i] + phi[(0, 1)] * ed0[i];
            let e_sim = qr[i] - x[i];
            worst = worst.max((e_sim - e_exact).abs());
        }
    }
    worst
}

/// Tolerance 1e-6. The law is exact in continuous time; the deviation comes from the
/// zero-order hold: over a step the held torque lags the ideal one by `u' (t - t_k)`, a
/// disturbance of mean `u' dt / 2` (an effective delay of `dt/2`), so the deviation is first
/// order in `dt` (RK4's own `O(dt^4)` error is far smaller). We check the first-order scaling
/// (halving `dt` halves the deviation, within 10 %; measured 3.0e-6 at `dt = 1e-5 s`, i.e.
/// `0.3 dt`) and that at `dt = 2e-6 s` it is below 1e-6.
#[test]
fn tracking_error_solves_the_linear_error_ode() {
    let d1 = max_error_deviation(4e-6);
    let d2 = max_error_deviation(2e-6);
    println!(
        "max |e_sim - e_exact|: dt = 4e-6 -> {d1:.3e}, dt = 2e-6 -> {d2:.3e}, ratio {:.3}",
        d1 / d2
    );
    assert!(d2 < 1e-6, "deviation {d2:e} at dt = 2e-6");
    assert!(
        (d1 / d2 - 2.0).abs() < 0.2,
        "not first order: ratio {}",
        d1 / d2
    );
}

/// PD with gravity compensation holds a set point of the fully actuated arm with zero
/// steady-state error (tolerance 1e-6 rad after 20 s; the slowest closed-loop pole is ~ -1 /s,
/// so the initial 0.7 rad error has decayed below 1e-8).
#[test]
fn pd_with_gravity_compensation_reaches_the_setpoint() {
    let target = vec![0.7, -0.4];
    let pd = JointPd::new(
        arm(),
        Reference::setpoint(target.clone()).unwrap(),
        vec![60.0, 30.0],
        vec![15.0, 8.0],
        true,
    )
    .unwrap();
    let b = run(&arm(), &pd, &[0.0; 4], &config(1e-3, 20_000, 0, 1), Some(1));
    let xf = b.final_state(0);
    println!(
        "PD + gravity final error: {:.2e}, {:.2e}",
        xf[0] - target[0],
        xf[1] - target[1]
    );
    assert!((xf[0] - target[0]).abs() < 1e-6 && (xf[1] - target[1]).abs() < 1e-6);
    // Without compensation the same gains leave a gravity droop.
    let pd0 = JointPd::new(
        arm(),
        Reference::setpoint(target.clone()).unwrap(),
        vec![60.0, 30.0],
        vec![15.0, 8.0],
        false,
    )
    .unwrap();
    let b0 = run(
        &arm(),
        &pd0,
        &[0.0; 4],
        &config(1e-3, 20_000, 0, 1),
        Some(1),
    );
    assert!((b0.final_state(0)[0] - target[0]).abs() > 1e-2);
}
