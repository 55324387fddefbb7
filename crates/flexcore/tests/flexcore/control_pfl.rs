//! Partial feedback linearization on the Acrobot: the linearized coordinate's acceleration
//! equals the commanded one; non-collocated PFL exposes the seed's zero dynamics; singular
//! coupling is reported.

use crate::support::{config, run};
use flexcore::control::{CollocatedPfl, Controller, NonCollocatedPfl, Reference, SingularPolicy};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::StatusCode;
use flexcore::{Mechanism, ModelError};
use std::f64::consts::PI;

/// Tolerance 1e-9 rad/s^2: `tau = Mbar v + hbar` makes `qdd_a = v` an algebraic identity, so
/// the only difference is rounding in the 2x2 solves (accelerations here are O(10), rounding
/// O(1e-14)); the recorded `u` at a record is the controller's output at that very state.
#[test]
fn collocated_pfl_imposes_the_commanded_acceleration() {
    let arm = TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    let reference = Reference::quintic(vec![0.0], vec![1.0], 0.0, 1.5).unwrap();
    let ctrl = CollocatedPfl::new(arm.clone(), reference, vec![40.0], vec![12.0]).unwrap();
    let x0 = [0.1, 0.2, 0.0, -0.3];
    let b = run(&arm, &ctrl, &x0, &config(1e-3, 3000, 1, 1), Some(1));
    assert_eq!(b.status[0].code, StatusCode::Ok);
    let mut worst: f64 = 0.0;
    let mut qdd = [0.0; 2];
    // The final record carries the input held over the last interval, not one computed there.
    for j in 0..b.t - 1 {
        let x = b.x_at(0, j);
        let t = j as f64 * 1e-3;
        arm.forward_dynamics(&mut (), &x[..2], &x[2..], b.u_at(0, j), &mut qdd)
            .unwrap();
        let v = ctrl.commanded_acceleration(t, x);
        worst = worst.max((qdd[1] - v[0]).abs());
    }
    println!(
        "collocated PFL: max |qdd_2 - v| = {worst:.3e} over {} states",
        b.t
    );
    assert!(worst < 1e-9);
    // And the elbow tracks the quintic.
    let xf = b.final_state(0);
    assert!((xf[1] - 1.0).abs() < 1e-3, "elbow at {}", xf[1]);
}

/// Non-collocated PFL on the seed's Acrobot holding `theta1` at the upright: the passive
/// acceleration equals the command (1e-9, as above), and `theta2` follows the seed's zero
/// dynamics `(8 + 4 cos th2) th2'' - 4 th2'^2 sin th2 - 80 sin th2 = 0`, linearized
/// `12 th2'' = 80 th2`: `theta2 = theta2(0) cosh(2.582 t)`. Starting exactly on `theta1 = pi`
/// at rest, the fitted growth rate of `log theta2` over `theta2 in [1e-4, 1e-2]` (where
/// `cosh ~ exp / 2` to 1e-7 and the nonlinearity changes the rate by < 1e-4) matches
/// `sqrt(80/12)` to 0.5 %.
#[test]
fn non_collocated_pfl_reveals_the_seed_zero_dynamics() {
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = NonCollocatedPfl::new(
        arm.clone(),
        Reference::setpoint(vec![PI]).unwrap(),
        vec![50.0],
        vec![14.0],
        1e-6,
        SingularPolicy::ZeroAndReport,
    )
    .unwrap();
    let dt = 1e-3;
    let x0 = [PI, 1e-6, 0.0, 0.0];
    let b = run(&arm, &ctrl, &x0, &config(dt, 3000, 1, 1), Some(1));
    let mut qdd = [0.0; 2];
    let mut worst: f64 = 0.0;
    let (mut ts, mut ls) = (vec![], vec![]);
    let mut hold: f64 = 0.0;
    for j in 0..b.t - 1 {
        let x = b.x_at(0, j);
        if !x[0].is_finite() {
            break;
        }
        if x[1].abs() > 0.5 {
            break;
        }
        arm.forward_dynamics(&mut (), &x[..2], &x[2..], b.u_at(0, j), &mut qdd)
            .unwrap();
        let v = ctrl.commanded_acceleration(j as f64 * dt, x);
        worst = worst.max((qdd[0] - v[0]).abs());
        // Between samples the held torque no longer imposes qdd_1 = v exactly (ZOH), so
        // theta1 drifts by O(dt^2) per step times the rate of change of the acceleration,
        // which grows with theta2; the PD pulls it back. Over the fit window it stays below
        // 1e-6 rad (1e-4 of theta2 there; measured 3.2e-7), too small to change the zero
        // dynamics.
        if x[1] < 1e-2 {
            hold = hold.max((x[0] - PI).abs());
        }
        if (1e-4..1e-2).contains(&x[1]) {
            ts.push(j as f64 * dt);
            ls.push(x[1].ln());
        }
    }
    let rate = slope(&ts, &ls);
    let predicted = (80.0_f64 / 12.0).sqrt();
    println!(
        "non-collocated PFL: max |qdd_1 - v_p| = {worst:.3e}; theta2 growth rate {rate:.4} /s \
         (predicted {predicted:.4}) over {} samples; max |theta1 - pi| = {hold:.2e}",
        ts.len()
    );
    assert!(worst < 1e-9);
    assert!(hold < 1e-6);
    assert!((rate / predicted - 1.0).abs() < 5e-3);
}

/// Least-squares slope of y(t).
pub fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let num: f64 = t.iter().zip(y).map(|(a, b)| (a - mt) * (b - my)).sum();
    let den: f64 = t.iter().map(|a| (a - mt) * (a - mt)).sum();
    num / den
}

/// A two-link arm with `I2 = 0`, `lc2 = l1 = 1`: `M12 = 1 + cos th2` vanishes at `th2 = pi`.
fn singular_arm() -> TwoLinkArm {
    TwoLinkArm::new(TwoLinkParams {
        m1: 1.0,
        m2: 1.0,
        l1: 1.0,
        l2: 1.0,
        lc1: 0.5,
        lc2: 1.0,
        i1: 0.1,
        i2: 0.0,
        b1: 0.0,
        b2: 0.0,
        gravity: [0.0, -9.81],
        actuated: [false, true],
    })
    .unwrap()
}

#[test]
fn singular_coupling_gives_zero_input_and_a_fault_or_nan() {
    let arm = singular_arm();
    let make = |policy| {
        NonCollocatedPfl::new(
            arm.clone(),
            Reference::setpoint(vec![0.5]).unwrap(),
            vec![10.0],
            vec![5.0],
            1e-6,
            policy,
        )
        .unwrap()
    };
    let ctrl = make(SingularPolicy::ZeroAndReport);
    let mut inst = ctrl.instance();
    let x_sing = [0.3, PI, 0.0, 0.0];
    inst.reset(0, &x_sing);
    assert_eq!(inst.fault(), None);
    let mut u = [1.0];
    // Regular state first: no fault.
    inst.control(0, 0.0, &[0.3, 0.5, 0.0, 0.0], &mut u);
    assert!(u[0].is_finite() && u[0] != 0.0);
    assert_eq!(inst.fault(), None);
    inst.control(1, 0.01, &x_sing, &mut u);
    assert_eq!(u[0], 0.0);
    let f = inst.fault().expect("fault recorded");
    assert_eq!((f.k, f.error), (1, ModelError::SingularCoupling));
    inst.reset(1, &x_sing);
    assert_eq!(inst.fault(), None, "reset clears the fault");

    // NaN policy: the batch engine flags the rollout non-finite at the singular step.
    let ctrl = make(SingularPolicy::Nan);
    let b = run(&arm, &ctrl, &x_sing, &config(1e-3, 10, 1, 1), Some(1));
    assert_eq!(b.status[0].code, StatusCode::NonFinite);
    assert_eq!(b.status[0].step, 0);
}
