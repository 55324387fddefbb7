//! The two-link arm's motor currents as states (`inductance`, `x = [q, qdot, i]`) against
//! closed forms, the algebraic-current model and the engine's other paths.

use flexcore::integrate::{DopriOptions, Integrator, IntegratorKind};
use flexcore::linearize::{energy_rate, state_derivative, state_jacobians, StateJacobians};
use flexcore::model::motor::DcMotor;
use flexcore::model::two_link::{Transmission, TwoLinkArm, TwoLinkParams};
use flexcore::Mechanism;
use nalgebra::DMatrix;

use crate::support::allocations;

const MOTOR: DcMotor = DcMotor {
    torque_constant: 0.2,
    back_emf: 0.2,
    resistance: 1.0,
};

/// A horizontal arm driven at the shoulder by a motor behind gear 5 (the algebraic-current
/// test of `tests/test_real_arms.py`), with winding inductance `l` (H; 0: algebraic).
fn shoulder_arm(l: f64, motor: DcMotor) -> TwoLinkArm {
    let params = TwoLinkParams {
        gravity: [0.0, 0.0],
        actuated: [true, false],
        b1: 0.2,
        b2: 0.5,
        ..TwoLinkParams::spong1995()
    };
    TwoLinkArm::new(params)
        .unwrap()
        .with_transmission(Transmission {
            gear: [5.0, 1.0],
            rotor_inertia: [0.0, 0.0],
        })
        .unwrap()
        .with_motors([motor, motor])
        .unwrap()
        .with_inductance([l, 0.0])
        .unwrap()
}

/// Integrates `xdot = f(x, u)` from `x` for `steps` steps of `dt` under the constant `u`.
fn integrate(
    arm: &TwoLinkArm,
    kind: IntegratorKind,
    x: &mut [f64],
    u: &[f64],
    dt: f64,
    steps: usize,
) {
    let mut integ = Integrator::new(kind, arm.nq(), arm.nx());
    let mut rhs = |x: &[f64], xd: &mut [f64]| arm.state_derivative(&mut (), x, u, xd);
    for _ in 0..steps {
        integ.advance(&mut rhs, x, dt).unwrap();
    }
}

#[test]
fn current_is_a_state_after_the_velocities() {
    let arm = shoulder_arm(0.01, MOTOR);
    assert_eq!((arm.nq(), arm.nu(), arm.n_extra(), arm.nx()), (2, 1, 1, 5));
    assert_eq!(arm.extra_state_name(0), "i1");
    // L = 0 is the algebraic model: no state, same struct as without the call.
    assert_eq!(shoulder_arm(0.0, MOTOR).nx(), 4);
    let plain = TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    assert_eq!(plain.clone().with_inductance([0.0, 0.0]).unwrap(), plain);
}

#[test]
fn electrical_step_response_of_a_clamped_rotor() {
    // K_e = 0 decouples the winding from the motion exactly (no back-EMF), as a clamped
    // rotor would: L di/dt = V - R i, so i(t) = V/R (1 - exp(-t R/L)). tau = L/R = 10 ms,
    // dt = 0.1 ms, 30 ms: RK4's local error (dt/tau)^5 / 120 ~ 1e-12 of V/R per step, so
    // the current is exact to 1e-9 A; DOPRI to its tolerance (rtol 1e-10). Semi-implicit
    // Euler gives the current an explicit Euler step: its own closed form
    // i_k = V/R (1 - (1 - dt R/L)^k), to rounding.
    let motor = DcMotor {
        back_emf: 0.0,
        ..MOTOR
    };
    let (l, r, v) = (0.01, 1.0, 6.0);
    let arm = shoulder_arm(l, motor);
    let exact = v / r * (1.0 - (-0.03 * r / l).exp());
    for (kind, tol) in [
        (IntegratorKind::Rk4, 1e-9),
        (
            IntegratorKind::DormandPrince(DopriOptions {
                rtol: 1e-10,
                atol: 1e-12,
                ..DopriOptions::default()
            }),
            1e-8,
        ),
        (IntegratorKind::Rosenbrock, 1e-6),
    ] {
        let mut x = [0.0; 5];
        integrate(&arm, kind, &mut x, &[v], 1e-4, 300);
        let err = (x[4] - exact).abs();
        assert!(err < tol, "{kind:?}: i = {} A, exact {exact} A", x[4]);
    }
    let mut x = [0.0; 5];
    integrate(
        &arm,
        IntegratorKind::SemiImplicitEuler,
        &mut x,
        &[v],
        1e-4,
        300,
    );
    let euler = v / r * (1.0 - (1.0 - 1e-4 * r / l).powi(300));
    assert!(
        (x[4] - euler).abs() < 1e-12,
        "i = {} A, Euler's {euler} A",
        x[4]
    );
}

#[test]
fn steady_state_equals_the_algebraic_model() {
    // qdot = n K_t V / (R b + n^2 K_t K_e) = 5 rad/s, i = (V - K_e n qdot) / R = 1 A at 6 V.
    // Slowest time constant about 4 s (the mechanics); 60 s at 10 ms leaves below 1e-7.
    let arm = shoulder_arm(0.05, MOTOR);
    let mut x = [0.0; 5];
    integrate(&arm, IntegratorKind::Rk4, &mut x, &[6.0], 0.01, 6000);
    let w = 5.0 * 0.2 * 6.0 / (0.2 + 25.0 * 0.2 * 0.2);
    assert!((x[2] - w).abs() < 1e-6 * w, "qdot = {}", x[2]);
    assert!((x[4] - 1.0).abs() < 1e-6, "i = {}", x[4]);
    assert!(x[3].abs() < 1e-6);
    // The algebraic model's current at that speed is the same.
    assert!((MOTOR.current(5.0, 6.0, x[2]) - x[4]).abs() < 1e-6);
}

#[test]
fn trajectory_converges_to_the_algebraic_model_at_first_order_in_l() {
    // The current lags the algebraic one by about L/R: the trajectory differs by O(L).
    // Halving L halves the difference over 2 s (observed ratio within 0.1 of 2). dt = 0.1 ms
    // resolves L/R >= 2 ms (RK4 is stable for dt < 2.78 L/R).
    let algebraic = shoulder_arm(0.0, MOTOR);
    let mut x_ref = [0.1, -0.2, 0.0, 0.0];
    integrate(
        &algebraic,
        IntegratorKind::Rk4,
        &mut x_ref,
        &[6.0],
        1e-4,
        20_000,
    );
    let gap = |l: f64| {
        let arm = shoulder_arm(l, MOTOR);
        let i0 = MOTOR.current(5.0, 6.0, 0.0);
        let mut x = [0.1, -0.2, 0.0, 0.0, i0];
        integrate(&arm, IntegratorKind::Rk4, &mut x, &[6.0], 1e-4, 20_000);
        (0..4).map(|k| (x[k] - x_ref[k]).abs()).fold(0.0, f64::max)
    };
    let (g1, g2) = (gap(4e-3), gap(2e-3));
    let ratio = g1 / g2;
    assert!(
        (ratio - 2.0).abs() < 0.1,
        "gaps {g1:e}, {g2:e}: ratio {ratio}"
    );
}

#[test]
fn power_balance_includes_the_winding() {
    // dE/dt = V i - P_d with E including 1/2 L i^2 and P_d the friction plus R i^2 (and the
    // conversion mismatch (K_e - K_t) n qdot i when K_e != K_t): exact (dual numbers), to
    // rounding. Both joints actuated, gravity on, K_e != K_t on one motor.
    let params = TwoLinkParams {
        actuated: [true, true],
        b1: 0.1,
        b2: 0.05,
        ..TwoLinkParams::spong1995()
    };
    let odd = DcMotor {
        back_emf: 0.15,
        ..MOTOR
    };
    let arm = TwoLinkArm::new(params)
        .unwrap()
        .with_transmission(Transmission {
            gear: [5.0, 2.0],
            rotor_inertia: [1e-3, 2e-3],
        })
        .unwrap()
        .with_motors([MOTOR, odd])
        .unwrap()
        .with_inductance([0.02, 0.005])
        .unwrap();
    let x = [0.4, -0.3, 1.2, -0.7, 0.8, -1.5];
    let u = [3.0, -2.0];
    let rate = energy_rate(&arm, &x, &u).unwrap();
    let input = u[0] * x[4] + u[1] * x[5];
    let dissipated = arm.state_dissipated_power(&mut (), &x);
    let by_hand = 0.1 * 1.2 * 1.2
        + 0.05 * 0.7 * 0.7
        + 1.0 * (0.8 * 0.8 + 1.5 * 1.5)
        + (0.15 - 0.2) * 2.0 * (-0.7) * (-1.5);
    assert!((dissipated - by_hand).abs() < 1e-14 * by_hand);
    assert!(
        (rate - (input - dissipated)).abs() < 1e-12 * (input.abs() + dissipated),
        "dE/dt = {rate}, V i - P_d = {}",
        input - dissipated
    );
    let e = arm.state_energy(&mut (), &x);
    let e_mech = arm.energy(&mut (), &x[..2], &x[2..4]);
    let magnetic = 0.5 * 0.02 * 0.8 * 0.8 + 0.5 * 0.005 * 1.5 * 1.5;
    assert!((e.kinetic - e_mech.kinetic - magnetic).abs() < 1e-15);
    assert_eq!(e.potential, e_mech.potential);
}

#[test]
fn linearization_matches_central_differences() {
    // Dual-number A, B against central differences (step 1e-6: truncation ~1e-12, rounding
    // ~1e-10 of the entries), 1e-7 relative to the largest entry.
    let arm = shoulder_arm(0.01, MOTOR);
    let x = [0.3, -0.5, 1.1, 0.4, 0.7];
    let u = [2.5];
    let (a, b) = state_jacobians(&arm, &x, &u).unwrap();
    let h = 1e-6;
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for j in 0..6 {
        let (mut xp, mut xm, mut up, mut um) = (x, x, u, u);
        if j < 5 {
            xp[j] += h;
            xm[j] -= h;
        } else {
            up[0] += h;
            um[0] -= h;
        }
        let fp = state_derivative(&arm, &xp, &up).unwrap();
        let fm = state_derivative(&arm, &xm, &um).unwrap();
        for i in 0..5 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let exact = if j < 5 { a[(i, j)] } else { b[(i, 0)] };
            assert!(
                (fd - exact).abs() < 1e-7 * scale,
                "({i}, {j}): {fd} vs {exact}"
            );
        }
    }
    // The voltage enters the current only (1/L), the current the mechanics only.
    assert_eq!(b[(4, 0)], 1.0 / 0.01);
    assert!((0..4).all(|i| b[(i, 0)] == 0.0));
    assert_eq!(a[(4, 4)], -1.0 / 0.01);
    assert_eq!(a[(4, 2)], -0.2 * 5.0 / 0.01);
}

#[test]
fn jacobian_workspace_allocates_nothing_and_matches() {
    let arm = shoulder_arm(0.01, MOTOR);
    let x = [0.3, -0.5, 1.1, 0.4, 0.7];
    let u = [2.5];
    let (a_ref, b_ref) = state_jacobians(&arm, &x, &u).unwrap();
    let mut ws = StateJacobians::new(&arm);
    let mut a = DMatrix::zeros(5, 5);
    let mut b = DMatrix::zeros(5, 1);
    let mut xdot = [0.0; 5];
    let before = allocations();
    for _ in 0..10 {
        ws.eval(&arm, &x, &u, &mut a, &mut b).unwrap();
        arm.state_derivative(&mut (), &x, &u, &mut xdot).unwrap();
        std::hint::black_box(arm.state_energy(&mut (), &x).total());
        std::hint::black_box(arm.state_dissipated_power(&mut (), &x));
    }
    assert_eq!(allocations() - before, 0);
    assert_eq!((a, b), (a_ref, b_ref));
}

#[test]
fn parameters_are_checked() {
    let base = || TwoLinkArm::new(TwoLinkParams::spong1995()).unwrap();
    // Torque input has no winding.
    let e = base().with_inductance([0.0, 0.01]).unwrap_err();
    assert_eq!(e.field, "inductance[1]");
    assert!(e.to_string().contains("input_type = 'voltage'"), "{e}");
    // An unactuated joint's entry is ignored.
    assert_eq!(base().with_inductance([0.5, 0.0]).unwrap().nx(), 4);
    let e = base()
        .with_motors([MOTOR, MOTOR])
        .unwrap()
        .with_inductance([0.0, -1.0])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "inductance[1] = -1 is invalid: expected a finite number >= 0"
    );
    // Both motors of a fully actuated arm have a current state, or neither.
    let full = TwoLinkArm::new(TwoLinkParams {
        actuated: [true, true],
        ..TwoLinkParams::spong1995()
    })
    .unwrap()
    .with_motors([MOTOR, MOTOR])
    .unwrap();
    let e = full.clone().with_inductance([0.01, 0.0]).unwrap_err();
    assert_eq!(e.field, "inductance[1]");
    let both = full.with_inductance([0.01, 0.02]).unwrap();
    assert_eq!(both.nx(), 6);
    assert_eq!(both.extra_state_name(1), "i2");
}
