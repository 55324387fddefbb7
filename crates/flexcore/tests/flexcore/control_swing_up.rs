//! Energy swing-up of Spong's Acrobot with a latched LQR catch.
//!
//! Setup (stated): `TwoLinkParams::spong1995()`; swing-up law of Tedrake's *Underactuated
//! Robotics* ch. 3 (Spong's energy pumping over collocated PFL) with `k1 = 20 /s^2`,
//! `k2 = 5 /s`, `k3 = 10 /(J s)`; torque limit `|u| <= 20 N m` on both phases; catch by LQR
//! `Q = diag(10, 10, 1, 1)`, `R = 1` about the upright (the weights of Drake's Acrobot example),
//! computed here by the matrix-sign Riccati solver from the exact (dual-number) linearization;
//! switching region `x~' P x~ <= 1000` with `P` the Riccati solution (a sublevel set of the LQR
//! cost-to-go, angle errors wrapped); RK4 at `dt = 2 ms`, control every step, 20 s.
//! The gains were chosen by a small sweep (k1 in {20, 50}, k2 in {5, 10}, k3 in {5, 10},
//! u_max in {20, 30, 40}); this combination balanced 256 / 256 there (other seed).

use crate::support::{config, lqr, max_real_eig, row_major, run, SplitMix};
use flexcore::control::{wrap_angle, EnergySwingUp, StateFeedback, SwitchCondition, Switching};
use flexcore::linearize::state_jacobians;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::StatusCode;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use std::sync::Arc;

const U_MAX: f64 = 20.0;

fn balanced(x: &[f64]) -> bool {
    wrap_angle(x[0] - PI).abs() < 0.05
        && wrap_angle(x[1]).abs() < 0.05
        && x[2].abs() < 0.1
        && x[3].abs() < 0.1
}

#[test]
fn swing_up_and_catch_balances_at_least_95_percent() {
    let arm = TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    let x_up = [PI, 0.0, 0.0, 0.0];
    let (a, b) = state_jacobians(&arm, &x_up, &[0.0]).unwrap();
    let q = DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 10.0, 1.0, 1.0]));
    let r = DMatrix::from_element(1, 1, 1.0);
    let (k, p) = lqr(&a, &b, &q, &r);
    let closed = &a - &b * &k;
    let spectral_abscissa = max_real_eig(&closed);
    println!(
        "LQR K = {:?}, max Re eig(A - BK) = {spectral_abscissa:.3}",
        row_major(&k)
    );
    assert!(spectral_abscissa < -0.1, "A - B K is not Hurwitz");

    let swing =
        Arc::new(EnergySwingUp::new(arm.clone(), &[PI, 0.0], 20.0, 5.0, 10.0, U_MAX).unwrap());
    let wrap = vec![true, true, false, false];
    let catch = Arc::new(
        StateFeedback::new(
            4,
            1,
            row_major(&k),
            x_up.to_vec(),
            vec![0.0],
            vec![-U_MAX],
            vec![U_MAX],
            wrap.clone(),
        )
        .unwrap(),
    );
    let region = SwitchCondition::quadratic(x_up.to_vec(), row_major(&p), wrap, 1000.0).unwrap();
    let ctrl = Switching::new(swing, catch, region.clone()).unwrap();

    // 256 perturbations of the hanging rest state (exact rest never moves: u_bar = qd1 E~ = 0).
    let n = 256;
    let mut rng = SplitMix(1995);
    let x0: Vec<f64> = (0..4 * n).map(|_| rng.uniform(-0.05, 0.05)).collect();
    for i in 0..n {
        assert!(
            !region.holds(&x0[4 * i..4 * i + 4]),
            "start inside the catch region"
        );
    }
    let dt = 0.002;
    let steps = 10_000; // 20 s
    let record_every = 50; // 0.1 s
    let res = run(&arm, &ctrl, &x0, &config(dt, steps, record_every, 1), None);

    let mut ok = 0;
    let mut catch_times = vec![];
    let mut u_peak: f64 = 0.0;
    for i in 0..n {
        if res.status[i].code != StatusCode::Ok {
            continue;
        }
        for j in 0..res.t {
            u_peak = u_peak.max(res.u_at(i, j)[0].abs());
        }
        // Balanced: inside the tolerance box for the whole last second, and at the end.
        let last_second = (res.t - 11..res.t).all(|j| balanced(res.x_at(i, j)));
        if last_second && balanced(res.final_state(i)) {
            ok += 1;
            if let Some(j) = (0..res.t).find(|&j| region.holds(res.x_at(i, j))) {
                catch_times.push((j * record_every) as f64 * dt);
            }
        }
    }
    catch_times.sort_by(f64::total_cmp);
    let rate = ok as f64 / n as f64;
    println!(
        "swing-up: {ok}/{n} balanced ({:.1} %), catch time median {:.1} s, max {:.1} s, peak |u| {u_peak:.2} N m",
        100.0 * rate,
        catch_times[catch_times.len() / 2],
        catch_times.last().unwrap()
    );
    assert!(u_peak <= U_MAX);
    assert!(rate >= 0.95, "only {ok}/{n} balanced");
}
