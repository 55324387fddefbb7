//! The winding current as a state in the per-joint drive layer (`inductance`,
//! `x = [q, qdot, i]`) on the three models that carry it (the flexible link's hub, a planar
//! chain's joints, the flexible-joint arm's motors), against closed forms, the
//! algebraic-current model and the engine's other paths. The two-link arm's own tests are in
//! `motor_inductance.rs`; both share `model::motor::Windings`.

use flexcore::integrate::{DopriOptions, Integrator, IntegratorKind};
use flexcore::linearize::{energy_rate, state_derivative, state_jacobians};
use flexcore::model::flexible_joint::{FlexibleJointArm, FLEXIBLE_JOINT_ARM};
use flexcore::model::flexible_link::{FlexibleLink, FLEXIBLE_LINK};
use flexcore::model::planar_chain::{PlanarChain, PLANAR_CHAIN};
use flexcore::model::preset;
use flexcore::schema::{Params, Value};
use flexcore::Mechanism;

/// Gear 5, `K_t` 0.2 N m/A, `R` 1 ohm (the bench of `tests/test_real_arms_extras.py`).
const GEAR: f64 = 5.0;
const KT: f64 = 0.2;
const R: f64 = 1.0;

/// The drive's table entries with back-EMF `ke` (V s/rad) and inductance `l` (H).
fn drive(ke: f64, l: f64) -> Vec<(&'static str, Value)> {
    vec![
        ("gear", Value::Real(GEAR)),
        ("torque_constant", Value::Real(KT)),
        ("back_emf", Value::Real(ke)),
        ("resistance", Value::Real(R)),
        ("inductance", Value::Real(l)),
    ]
}

fn voltage() -> (&'static str, Value) {
    ("input_type", Value::Choice("voltage".into()))
}

/// The horizontal bench: the classic link, modes damped at 20 %, hub friction 0.05 N m s/rad.
fn bench_link(ke: f64, l: f64) -> FlexibleLink {
    let mut p = preset("flexible_link", "classic").unwrap();
    for (k, v) in drive(ke, l).into_iter().chain([
        voltage(),
        ("damping_ratio", Value::Real(0.2)),
        ("hub_friction", Value::Real(0.05)),
    ]) {
        p.set(k, v);
    }
    FlexibleLink::from_params(&FLEXIBLE_LINK.resolve(&p, "").unwrap()).unwrap()
}

fn rigid(joint_friction: f64, with: &[(&'static str, Value)]) -> Params {
    let mut t = Params::new()
        .with("body", Value::Choice("rigid".into()))
        .with("mass", Value::Real(1.0))
        .with("length", Value::Real(0.5))
        .with("joint_friction", Value::Real(joint_friction));
    for (k, v) in with {
        t.set(k, v.clone());
    }
    t
}

/// A horizontal one-link chain (1 kg, 0.5 m, joint friction 0.05 N m s/rad) with the drive.
fn bench_chain(ke: f64, l: f64) -> PlanarChain {
    let p = Params::new()
        .with("links", Value::Tables(vec![rigid(0.05, &drive(ke, l))]))
        .with("gravity", Value::Vector2([0.0, 0.0]))
        .with(voltage().0, voltage().1);
    PlanarChain::from_params(&PLANAR_CHAIN.resolve(&p, "").unwrap()).unwrap()
}

/// A two-link chain under gravity, both joints driven (motors with different `L`), the second
/// link flexible: several windings, the mechanics coupled.
fn two_motor_chain(ke: f64, l: [f64; 2]) -> PlanarChain {
    let mut flex = Params::new()
        .with("body", Value::Choice("flexible".into()))
        .with("length", Value::Real(0.6))
        .with("linear_density", Value::Real(0.5))
        .with("flexural_rigidity", Value::Real(2.0))
        .with("modes", Value::Integer(2))
        .with("joint_friction", Value::Real(0.02));
    for (k, v) in drive(ke, l[1]) {
        flex.set(k, v);
    }
    flex.set("gear", Value::Real(2.0));
    let p = Params::new()
        .with(
            "links",
            Value::Tables(vec![rigid(0.05, &drive(0.2, l[0])), flex]),
        )
        .with(voltage().0, voltage().1);
    PlanarChain::from_params(&PLANAR_CHAIN.resolve(&p, "").unwrap()).unwrap()
}

/// The horizontal one-link flexible-joint arm of `tests/test_real_arms_extras.py`: link
/// friction 0.05, motor friction 0.01 N m s/rad, spring 50 N m/rad, motor inertia 0.02.
fn bench_fja(ke: f64, l: f64) -> FlexibleJointArm {
    let joint = Params::new()
        .with("motor_inertia", Value::Real(0.02))
        .with("stiffness", Value::Real(50.0))
        .with("damping", Value::Real(0.5))
        .with("motor_friction", Value::Real(0.01));
    let p = Params::new()
        .with("links", Value::Tables(vec![rigid(0.05, &drive(ke, l))]))
        .with("joints", Value::Tables(vec![joint]))
        .with("gravity", Value::Vector2([0.0, 0.0]))
        .with(voltage().0, voltage().1);
    FlexibleJointArm::from_params(&FLEXIBLE_JOINT_ARM.resolve(&p, "").unwrap()).unwrap()
}

/// Integrates `xdot = f(x, u)` from `x` for `steps` steps of `dt` under the constant `u`.
fn integrate<M: Mechanism>(
    m: &M,
    kind: IntegratorKind,
    x: &mut [f64],
    u: &[f64],
    dt: f64,
    steps: usize,
) -> Result<(), String> {
    let mut data = m.make_data::<f64>();
    let mut integ = Integrator::new(kind, m.nq(), m.nx());
    let mut rhs = |x: &[f64], xd: &mut [f64]| m.state_derivative(&mut data, x, u, xd);
    for _ in 0..steps {
        integ
            .advance(&mut rhs, x, dt)
            .map_err(|e| format!("{e:?}"))?;
    }
    Ok(())
}

/// Runs `check` on the three bench models built with back-EMF `ke` and inductance `l`; the
/// usize is the coordinate whose speed is the motor's (the hub, the joint, the motor angle)
/// and `b` the viscous friction the motor carries at a steady speed.
macro_rules! on_each_bench {
    ($check:ident) => {
        $check("flexible_link", bench_link, 0, 0.05);
        $check("planar_chain", bench_chain, 0, 0.05);
        // The spring turns with link and motor: both frictions load the motor.
        $check("flexible_joint_arm", bench_fja, 1, 0.05 + 0.01);
    };
}

#[test]
fn the_current_is_a_state_named_as_the_two_link_arms() {
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, _m: usize, _b: f64) {
        let (with, without) = (build(0.2, 0.01), build(0.2, 0.0));
        assert_eq!(with.n_extra(), 1, "{name}");
        assert_eq!(with.nx(), 2 * with.nq() + 1, "{name}");
        assert_eq!(with.extra_state_name(0), "i1", "{name}");
        assert_eq!(with.extra_states_parameter().0, "inductance");
        assert_eq!(without.nx(), 2 * without.nq(), "{name}");
    }
    on_each_bench!(check);
    let chain = two_motor_chain(0.2, [0.01, 0.02]);
    assert_eq!(
        (chain.n_extra(), chain.extra_state_name(1)),
        (2, "i2".into())
    );
    assert!(bench_link(0.2, 0.01).as_flexible_link().is_none());
}

#[test]
fn electrical_step_response_of_a_clamped_rotor() {
    // K_e = 0 decouples the winding from the motion exactly: L di/dt = V - R i, so
    // i(t) = V/R (1 - exp(-t R/L)). L/R = 10 ms, dt = 0.1 ms, 30 ms: RK4's local error
    // (dt/tau)^5 / 120 ~ 1e-12 of V/R per step, so 1e-9 A; DOPRI to its tolerance (rtol 1e-10:
    // 1e-8 A); Rosenbrock (second order) 1e-6 A; semi-implicit Euler steps the current by
    // explicit Euler: its discrete closed form i_k = V/R (1 - (1 - dt R/L)^k), to rounding.
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, _m: usize, _b: f64) {
        let (l, v) = (0.01, 6.0);
        let arm = build(0.0, l);
        let nx = arm.nx();
        let exact = v / R * (1.0 - (-0.03 * R / l).exp());
        let dopri = IntegratorKind::DormandPrince(DopriOptions {
            rtol: 1e-10,
            atol: 1e-12,
            ..DopriOptions::default()
        });
        for (kind, tol) in [
            (IntegratorKind::Rk4, 1e-9),
            (dopri, 1e-8),
            (IntegratorKind::Rosenbrock, 1e-6),
        ] {
            let mut x = vec![0.0; nx];
            integrate(&arm, kind, &mut x, &[v], 1e-4, 300).unwrap();
            let err = (x[nx - 1] - exact).abs();
            assert!(
                err < tol,
                "{name} {kind:?}: i = {} A, exact {exact}",
                x[nx - 1]
            );
        }
        let mut x = vec![0.0; nx];
        let sie = IntegratorKind::SemiImplicitEuler;
        integrate(&arm, sie, &mut x, &[v], 1e-4, 300).unwrap();
        let euler = v / R * (1.0 - (1.0 - 1e-4 * R / l).powi(300));
        assert!((x[nx - 1] - euler).abs() < 1e-12, "{name}: {}", x[nx - 1]);
    }
    on_each_bench!(check);
}

#[test]
fn steady_state_is_the_bench_closed_form_and_the_algebraic_models() {
    // 6 V: qdot = n K_t V / (R b + n^2 K_t K_e), i = (V - K_e n qdot) / R, with and without
    // the winding state (L = 5 ms). RK4 at 1 ms for 20 s: the slowest time constant is about
    // 0.5 s (e^-40 left), L/R = 5 ms is resolved (RK4 is stable below 2.78 L/R).
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, m: usize, b: f64) {
        let (ke, v) = (0.2, 6.0);
        let w = GEAR * KT * v / (R * b + GEAR * GEAR * KT * ke);
        let current = (v - ke * GEAR * w) / R;
        let (arm, algebraic) = (build(ke, 0.005), build(ke, 0.0));
        let (nq, nx) = (arm.nq(), arm.nx());
        let mut x = vec![0.0; nx];
        integrate(&arm, IntegratorKind::Rk4, &mut x, &[v], 1e-3, 20_000).unwrap();
        let mut x0 = vec![0.0; 2 * nq];
        integrate(&algebraic, IntegratorKind::Rk4, &mut x0, &[v], 1e-3, 20_000).unwrap();
        assert!(
            (x[nq + m] - w).abs() < 1e-6 * w,
            "{name}: {} vs {w}",
            x[nq + m]
        );
        assert!(
            (x[nx - 1] - current).abs() < 1e-6,
            "{name}: i = {}",
            x[nx - 1]
        );
        for k in nq..2 * nq {
            assert!((x[k] - x0[k]).abs() < 1e-6 * w, "{name}: qdot[{k}]");
        }
    }
    on_each_bench!(check);
}

#[test]
fn trajectory_converges_to_the_algebraic_model_at_first_order_in_l() {
    // The current lags the algebraic one by about L/R: the trajectory differs by O(L), so
    // halving L halves the gap over 2 s (ratio within 0.1 of 2, as on the two-link arm).
    // dt = 0.1 ms resolves L/R >= 2 ms; every run starts at the algebraic current V/R.
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, _m: usize, _b: f64) {
        let (ke, v) = (0.2, 6.0);
        let algebraic = build(ke, 0.0);
        let nq = algebraic.nq();
        let mut x_ref = vec![0.0; 2 * nq];
        integrate(
            &algebraic,
            IntegratorKind::Rk4,
            &mut x_ref,
            &[v],
            1e-4,
            20_000,
        )
        .unwrap();
        let gap = |l: f64| {
            let arm = build(ke, l);
            let mut x = vec![0.0; 2 * nq + 1];
            x[2 * nq] = v / R;
            integrate(&arm, IntegratorKind::Rk4, &mut x, &[v], 1e-4, 20_000).unwrap();
            (0..2 * nq)
                .map(|k| (x[k] - x_ref[k]).abs())
                .fold(0.0, f64::max)
        };
        let (g1, g2) = (gap(4e-3), gap(2e-3));
        let ratio = g1 / g2;
        assert!(
            (ratio - 2.0).abs() < 0.1,
            "{name}: {g1:e} / {g2:e} = {ratio}"
        );
    }
    on_each_bench!(check);
}

/// `dE/dt` (exact, dual numbers) against `V' i - P_d` at `x`, `P_d` including every winding's
/// `R i^2` and conversion mismatch `(K_e - K_t) n qdot_m i`, which `by_hand` gives.
fn power_balance<M: Mechanism>(name: &str, arm: &M, x: &[f64], u: &[f64], by_hand: f64) {
    let (nq, nx) = (arm.nq(), arm.nx());
    let mut data = arm.make_data::<f64>();
    let rate = energy_rate(arm, x, u).unwrap();
    let input: f64 = (0..arm.nu()).map(|k| u[k] * x[2 * nq + k]).sum();
    let dissipated = arm.state_dissipated_power(&mut data, x);
    let winding = dissipated - arm.dissipated_power(&mut data, &x[..nq], &x[nq..2 * nq]);
    assert!(
        (winding - by_hand).abs() < 1e-13 * by_hand.abs(),
        "{name}: {winding} vs {by_hand}"
    );
    let scale = input.abs() + dissipated.abs();
    assert!(
        (rate - (input - dissipated)).abs() < 1e-12 * scale,
        "{name}: {rate}"
    );
    let e = arm.state_energy(&mut data, x);
    let mech = arm.energy(&mut data, &x[..nq], &x[nq..2 * nq]);
    assert_eq!(e.potential, mech.potential);
    let magnetic = e.kinetic - mech.kinetic;
    assert!(magnetic > 0.0 && nx == 2 * nq + arm.nu(), "{name}");
}

#[test]
fn power_balance_includes_the_winding() {
    // K_e = 0.15 != K_t = 0.2 on the benches (the mismatch term is then nonzero); the
    // two-motor chain under gravity, both windings, mixed constants. To rounding: 1e-12 of
    // the powers (dual-number dE/dt), the winding's share to 1e-13.
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, m: usize, _b: f64) {
        let arm = build(0.15, 0.02);
        let nq = arm.nq();
        let mut x: Vec<f64> = (0..2 * nq).map(|k| 0.3 - 0.11 * k as f64).collect();
        x.push(0.8);
        let (i, w) = (0.8, x[nq + m]);
        let by_hand = R * i * i + (0.15 - KT) * GEAR * w * i;
        power_balance(name, &arm, &x, &[3.0], by_hand);
    }
    on_each_bench!(check);
    let chain = two_motor_chain(0.15, [0.02, 0.005]);
    let nq = chain.nq();
    let mut x: Vec<f64> = (0..2 * nq).map(|k| 0.4 - 0.13 * k as f64).collect();
    x.extend([0.8, -1.5]);
    // Joint 1: K_e = K_t (no mismatch); joint 2: gear 2, K_e = 0.15.
    let by_hand = R * 0.8 * 0.8 + R * 1.5 * 1.5 + (0.15 - KT) * 2.0 * x[nq + 1] * -1.5;
    power_balance("two-motor chain", &chain, &x, &[3.0, -2.0], by_hand);
}

#[test]
fn linearization_matches_central_differences() {
    // Dual-number A, B against central differences (step 1e-6: truncation ~1e-12, rounding
    // ~1e-10 of the entries), 1e-7 relative to the largest entry; the voltage enters the
    // current only (1/L), the current the mechanics (n K_t through M^-1).
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, m: usize, _b: f64) {
        let l = 0.01;
        let arm = build(0.2, l);
        let (nq, nx) = (arm.nq(), arm.nx());
        // Modal amplitudes of a few centimetres: at 0.13 / -0.04 / -0.21 the link's mass
        // matrix has an eigenvalue -0.63 (beyond the model's range, whatever the winding).
        let mut x: Vec<f64> = (0..2 * nq).map(|k| 0.06 - 0.034 * k as f64).collect();
        x.push(0.7);
        let u = [2.5];
        let (a, b) = state_jacobians(&arm, &x, &u).expect(name);
        let scale = a.amax();
        let h = 1e-6;
        for j in 0..=nx {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u, u);
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[0] += h;
                um[0] -= h;
            }
            let fp = state_derivative(&arm, &xp, &up).unwrap();
            let fm = state_derivative(&arm, &xm, &um).unwrap();
            for i in 0..nx {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let exact = if j < nx { a[(i, j)] } else { b[(i, 0)] };
                assert!(
                    (fd - exact).abs() < 1e-7 * scale,
                    "{name} ({i}, {j}): {fd} vs {exact}"
                );
            }
        }
        assert_eq!(b[(nx - 1, 0)], 1.0 / l, "{name}");
        assert!((0..nx - 1).all(|i| b[(i, 0)] == 0.0), "{name}");
        assert_eq!(a[(nx - 1, nx - 1)], -R / l, "{name}");
        assert_eq!(a[(nx - 1, nq + m)], -0.2 * GEAR / l, "{name}");
    }
    on_each_bench!(check);
}

#[test]
fn rosenbrock_steps_a_stiff_winding_where_rk4_fails() {
    // L/R = 1e-5 s with dt = 2 ms (200 winding time constants a step): RK4's stability
    // bound dt < 2.78 L/R is broken 70-fold and it blows up; the linearly implicit
    // Rosenbrock method (exact Jacobian) is stable and, being consistent, reaches the
    // steady state exactly: the bench's closed form to 1e-6 after 20 s.
    fn check<M: Mechanism>(name: &str, build: impl Fn(f64, f64) -> M, m: usize, b: f64) {
        let (ke, v) = (0.2, 6.0);
        let arm = build(ke, 1e-5);
        let (nq, nx) = (arm.nq(), arm.nx());
        let mut x = vec![0.0; nx];
        let rk4 = integrate(&arm, IntegratorKind::Rk4, &mut x, &[v], 2e-3, 200);
        assert!(
            rk4.is_err() || !x.iter().all(|v| v.abs() < 1e6),
            "{name}: RK4 stayed bounded"
        );
        let mut x = vec![0.0; nx];
        integrate(&arm, IntegratorKind::Rosenbrock, &mut x, &[v], 2e-3, 10_000).unwrap();
        let w = GEAR * KT * v / (R * b + GEAR * GEAR * KT * ke);
        assert!(
            (x[nq + m] - w).abs() < 1e-6 * w,
            "{name}: {} vs {w}",
            x[nq + m]
        );
        assert!((x[nx - 1] - (v - ke * GEAR * w) / R).abs() < 1e-6, "{name}");
    }
    on_each_bench!(check);
}

#[test]
fn parameters_are_checked() {
    // Torque input has no winding: the field and the fix are named.
    let mut p = preset("flexible_link", "classic").unwrap();
    p.set("inductance", Value::Real(0.01));
    let e = FlexibleLink::from_params(&FLEXIBLE_LINK.resolve(&p, "").unwrap()).unwrap_err();
    assert_eq!(e.field, "inductance");
    assert!(e.to_string().contains("input_type = 'voltage'"), "{e}");
    // Every input's current is a state, or none.
    let build = |l: [f64; 2]| {
        let mut links = vec![
            rigid(0.05, &drive(0.2, l[0])),
            rigid(0.05, &drive(0.2, l[1])),
        ];
        links[1].set("inductance", Value::Real(l[1]));
        let p = Params::new()
            .with("links", Value::Tables(links))
            .with(voltage().0, voltage().1);
        PlanarChain::from_params(&PLANAR_CHAIN.resolve(&p, "").unwrap())
    };
    let e = build([0.01, 0.0]).unwrap_err();
    assert_eq!(e.field, "links[1].inductance");
    assert!(e.to_string().contains("links[0].inductance = 0.01"), "{e}");
    assert_eq!(build([0.01, 0.02]).unwrap().nx(), 6);
    assert_eq!(build([0.0, 0.0]).unwrap().nx(), 4);
    let mut p = PLANAR_CHAIN
        .resolve(
            &Params::new().with(
                "links",
                Value::Tables(vec![rigid(0.05, &[("inductance", Value::Real(-1.0))])]),
            ),
            "",
        )
        .unwrap_err()
        .to_string();
    p.truncate(60);
    assert!(p.starts_with("links[0].inductance = -1 is invalid"), "{p}");
}
