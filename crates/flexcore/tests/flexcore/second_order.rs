//! The single flexible link's second-order (foreshortening) option, `second_order = true`.

use crate::support::{bias_from_lagrange, power_balance, rel_diff, rk4_step, SplitMix};
use flexcore::beam::quadrature::{gauss_legendre, Quadrature};
use flexcore::beam::{BoundaryCondition, ModalData, UniformBeam};
use flexcore::linearize::state_jacobians;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::{Mechanism, OutputKind};
use nalgebra::DMatrix;

const L: f64 = 1.0;
const RHO: f64 = 1.0;
const EI: f64 = 10.0;
const JH: f64 = 0.1;
const MP: f64 = 0.1;
const JP: f64 = 0.002;

fn bc() -> BoundaryCondition {
    BoundaryCondition::ClampedMass {
        mass: MP,
        inertia: JP,
    }
}

fn modal(n: usize, zeta: f64) -> ModalData {
    UniformBeam::new(L, RHO, EI)
        .unwrap()
        .modal_data(n, bc(), zeta)
        .unwrap()
}

fn link(n: usize, second_order: bool, gravity: [f64; 2], zeta: f64, b: f64) -> FlexibleLink {
    FlexibleLink::new(
        modal(n, zeta),
        FlexibleLinkParams {
            hub_inertia: JH,
            tip_mass: MP,
            tip_inertia: JP,
            gravity,
            hub_friction: b,
            centrifugal_stiffening: true,
            second_order,
            exact_kinematics: false,
        },
    )
    .unwrap()
}

/// A large-deflection state: tip deflection up to about 0.3 L, rates of a fast slew.
fn random_state(rng: &mut SplitMix, n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..=n)
        .map(|i| {
            if i == 0 {
                rng.uniform(-3.0, 3.0)
            } else {
                rng.uniform(-0.15, 0.15) / i as f64
            }
        })
        .collect();
    let qd = (0..=n)
        .map(|i| rng.uniform(-4.0, 4.0) / (i + 1) as f64)
        .collect();
    (q, qd)
}

/// The kinetic and potential energy of the link whose point of arc length `x` is at
/// `(x + u(x)) e1 + w(x) e2`, `u = -1/2 int_0^x w'^2`, with the strain energy of the curvature
/// to second order, computed independently of the model:
/// exact mode shapes (`UniformBeam::modes`), `u` and `udot` by nested Gauss quadrature at every
/// point, `|rdot|^2` in full (no expansion).
fn reference_energy(n: usize, gravity: [f64; 2], q: &[f64], qd: &[f64]) -> (f64, f64) {
    let modes = UniformBeam::new(L, RHO, EI)
        .unwrap()
        .modes(n, bc())
        .unwrap();
    let (th, delta) = (q[0], &q[1..]);
    let (thd, deltad) = (qd[0], &qd[1..]);
    let eval = |x: f64| -> [f64; 4] {
        // w, w', wdot, wdot'
        let mut r = [0.0; 4];
        for (i, m) in modes.iter().enumerate() {
            let [p, dp, _, _] = m.eval(x);
            r[0] += p * delta[i];
            r[1] += dp * delta[i];
            r[2] += p * deltad[i];
            r[3] += dp * deltad[i];
        }
        r
    };
    let (z, wz) = gauss_legendre(12);
    let shortening = |x: f64| -> (f64, f64) {
        // u(x), udot(x) over 8 panels of [0, x].
        let (mut u, mut ud) = (0.0, 0.0);
        let h = x / 8.0;
        for p in 0..8 {
            for (zi, wi) in z.iter().zip(&wz) {
                let s = h * (p as f64 + 0.5 + 0.5 * zi);
                let e = eval(s);
                u -= 0.5 * 0.5 * h * wi * e[1] * e[1];
                ud -= 0.5 * h * wi * e[1] * e[3];
            }
        }
        (u, ud)
    };
    let (e1, e2) = ([th.sin(), -th.cos()], [th.cos(), th.sin()]);
    let g1 = gravity[0] * e1[0] + gravity[1] * e1[1];
    let g2 = gravity[0] * e2[0] + gravity[1] * e2[1];
    // Kinetic energy and gravity potential per unit mass at x.
    let point = |x: f64| -> (f64, f64) {
        let e = eval(x);
        let (u, ud) = shortening(x);
        let (w, wd) = (e[0], e[2]);
        let v1 = ud - w * thd;
        let v2 = wd + (x + u) * thd;
        (0.5 * (v1 * v1 + v2 * v2), -(g1 * (x + u) + g2 * w))
    };
    let quad = Quadrature::composite(0.0, L, 16, 12);
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for (&x, &w) in quad.nodes.iter().zip(&quad.weights) {
        let (t, v) = point(x);
        kinetic += RHO * w * t;
        potential += RHO * w * v;
    }
    let (t, v) = point(L);
    kinetic += MP * t + 0.5 * JH * thd * thd + 0.5 * JP * (thd + eval(L)[3]).powi(2);
    potential += MP * v;
    // Strain energy with the curvature of the inextensible beam to second order,
    // `kappa^2 = w''^2 / (1 - w'^2) ~ w''^2 (1 + w'^2)`.
    let mut elastic = 0.0;
    for (&x, &w) in quad.nodes.iter().zip(&quad.weights) {
        let curvature: f64 = modes
            .iter()
            .enumerate()
            .map(|(i, m)| m.eval(x)[2] * delta[i])
            .sum();
        let slope = eval(x)[1];
        elastic += 0.5 * EI * w * curvature * curvature * (1.0 + slope * slope);
    }
    (kinetic, potential + elastic)
}

/// The model's energy is that of the shortened positions (kinetic and gravity's potential,
/// by quadrature of `|rdot|^2`) and of the second-order curvature, computed independently from
/// the exact mode shapes. Tolerance `1e-5` relative: the Hermite interpolation of the shapes
/// between table nodes inside the model's node data (about `1e-6` in slopes and `1e-4` in
/// curvatures for three modes); the second-order terms are up to 10 % of the total.
#[test]
fn energy_is_that_of_the_shortened_beam() {
    let mut rng = SplitMix::new(19);
    let g = [0.0, -9.81];
    for n in [1, 3] {
        let m = link(n, true, g, 0.0, 0.0);
        let mut d = m.make_data::<f64>();
        for _ in 0..10 {
            let (q, qd) = random_state(&mut rng, n);
            let e = m.energy(&mut d, &q, &qd);
            let (tk, vk) = reference_energy(n, g, &q, &qd);
            let scale = tk.abs() + vk.abs();
            assert!(
                (e.kinetic - tk).abs() < 1e-5 * scale,
                "n = {n}: kinetic {} against {tk}",
                e.kinetic
            );
            assert!(
                (e.potential - vk).abs() < 1e-5 * scale,
                "n = {n}: potential {} against {vk}",
                e.potential
            );
        }
    }
}

/// `h` equals the bias rebuilt from the energies by Lagrange's equations (exact dual
/// derivatives of `T` and `V`, so the hand-derived Coriolis, centrifugal and gravity terms of
/// the second-order part are checked against its energy), with gravity, damping and friction.
/// Tolerance `1e-11` relative: rounding of sums over the nodes.
#[test]
fn second_order_bias_matches_lagrange_equations() {
    let mut rng = SplitMix::new(7);
    for gravity in [[0.0, 0.0], [3.0, -9.81]] {
        let m = link(3, true, gravity, 0.02, 0.1);
        let mut d = m.make_data::<f64>();
        for _ in 0..20 {
            let (q, qd) = random_state(&mut rng, 3);
            let mut h = vec![0.0; 4];
            m.bias(&mut d, &q, &qd, &mut h);
            let r = bias_from_lagrange(&m, &q, &qd);
            assert!(rel_diff(&h, &r) < 1e-11, "{h:?} against {r:?}");
        }
    }
}

/// `dE/dt = qdot^T B u - P_diss` along the motion (exact by dual numbers) and `M` symmetric
/// positive definite, at large deflections. Tolerance `1e-10` relative to the input power scale.
#[test]
fn second_order_power_balance_and_spd_mass() {
    let mut rng = SplitMix::new(11);
    let m = link(3, true, [0.5, -9.81], 0.02, 0.1);
    let mut d = m.make_data::<f64>();
    for _ in 0..20 {
        let (q, qd) = random_state(&mut rng, 3);
        let u = [rng.uniform(-5.0, 5.0)];
        let (de, p) = power_balance(&m, &q, &qd, &u);
        assert!(
            (de - p).abs() < 1e-10 * (1.0 + p.abs()),
            "dE/dt {de} against {p}"
        );
        let mut mm = DMatrix::zeros(4, 4);
        m.mass_matrix(&mut d, &q, &mut mm);
        assert!((&mm - mm.transpose()).amax() < 1e-14 * mm.amax());
        assert!(mm.cholesky().is_some());
    }
}

/// Largest `|E - E0|` over `t` in `[0, 1]` s of an undamped, unforced RK4 run from a large
/// deflection (tip about 0.3 m) with the hub spinning at 3 rad/s, horizontal.
fn energy_drift(m: &FlexibleLink, dt: f64) -> (f64, f64) {
    let mut d = m.make_data::<f64>();
    let mut x = vec![0.0, 0.15, -0.01, 0.002, 3.0, 0.0, 0.0, 0.0];
    let energy = |d: &mut _, x: &[f64]| m.energy(d, &x[..4], &x[4..]).total();
    let e0 = energy(&mut d, &x);
    let mut drift: f64 = 0.0;
    for _ in 0..(1.0 / dt).round() as usize {
        rk4_step(m, &mut d, &mut x, &[0.0], dt);
        drift = drift.max((energy(&mut d, &x) - e0).abs());
    }
    (drift, e0)
}

/// Energy conserved (undamped, unforced, horizontal): with RK4 at `dt = 0.25 ms` the drift
/// over 1 s stays below `2e-8 E0` (measured `2.1e-9 E0`), and halving the step from 0.5 ms
/// divides it by at least 10 (RK4's fourth order gives 16; measured 31): the drift is the
/// integrator's, not the model's.
#[test]
fn second_order_conserves_energy() {
    let m = link(3, true, [0.0, 0.0], 0.0, 0.0);
    let (coarse, e0) = energy_drift(&m, 5e-4);
    let (fine, _) = energy_drift(&m, 2.5e-4);
    println!("E0 = {e0:.6} J, drift {coarse:.3e} (0.5 ms), {fine:.3e} (0.25 ms)");
    assert!(fine < 2e-8 * e0, "drift {fine} of {e0}");
    assert!(coarse / fine > 10.0, "drift ratio {}", coarse / fine);
}

/// Largest difference of the tip deflection `w(L)` (m) between the second-order link and
/// today's link (stiffening on) over 0.5 s of free motion from `amplitude` times a fixed
/// state, horizontal (under gravity the shortening adds gravity's geometric stiffness, a term
/// linear in the deflection that today's model lacks).
fn gap(amplitude: f64) -> f64 {
    let (a, b) = (
        link(3, true, [0.0, 0.0], 0.0, 0.0),
        link(3, false, [0.0, 0.0], 0.0, 0.0),
    );
    let x0 = [0.0, 1.0, -0.2, 0.05, 1.0, 2.0, 0.0, 0.0];
    let mut xa: Vec<f64> = x0.iter().map(|v| amplitude * v).collect();
    let mut xb = xa.clone();
    let (mut da, mut db) = (a.make_data::<f64>(), b.make_data::<f64>());
    let tip = a.modal().tip_deflection().to_vec();
    let w = |x: &[f64]| -> f64 { (0..3).map(|i| tip[i] * x[i + 1]).sum() };
    let mut g: f64 = 0.0;
    for _ in 0..500 {
        rk4_step(&a, &mut da, &mut xa, &[0.0], 1e-3);
        rk4_step(&b, &mut db, &mut xb, &[0.0], 1e-3);
        g = g.max((w(&xa) - w(&xb)).abs());
    }
    g
}

/// At small deflection the option reduces to today's model: the terms it adds are cubic in
/// the state in the equations of motion, so the trajectories differ by `O(amplitude^3)`.
/// Measured exponent `log2(gap(2a) / gap(a))` in `[2.9, 3.1]` at amplitudes `1e-3` and `2e-3`
/// (tip deflections of a few mm; the next order adds `O(a^2)` relative).
#[test]
fn second_order_reduces_to_linear_model_at_small_deflection() {
    let (g1, g2) = (gap(1e-3), gap(2e-3));
    let exponent = (g2 / g1).log2();
    println!("gap {g1:.3e} m, {g2:.3e} m: exponent {exponent:.4}");
    assert!((2.9..3.1).contains(&exponent), "exponent {exponent}");
    assert!(g1 > 0.0);
}

/// The dual-number Jacobians (`state_jacobians`) equal central finite differences of
/// `state_derivative` at large-deflection states. Tolerance `1e-6` relative to the largest
/// entry: the `O(h^2)` truncation and `O(eps / h)` rounding of differences at `h = 1e-6`.
#[test]
fn second_order_jacobian_matches_finite_differences() {
    let mut rng = SplitMix::new(23);
    let m = link(3, true, [0.0, -9.81], 0.02, 0.05);
    let mut d = m.make_data::<f64>();
    for _ in 0..5 {
        let (q, qd) = random_state(&mut rng, 3);
        let x: Vec<f64> = q.iter().chain(&qd).copied().collect();
        let u = [1.5];
        let (a, b) = state_jacobians(&m, &x, &u).unwrap();
        let h = 1e-6;
        let mut fd = DMatrix::zeros(8, 9);
        for j in 0..9 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            let (mut up, mut um) = (u, u);
            if j < 8 {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[0] += h;
                um[0] -= h;
            }
            let (mut fp, mut fm) = (vec![0.0; 8], vec![0.0; 8]);
            m.state_derivative(&mut d, &xp, &up, &mut fp).unwrap();
            m.state_derivative(&mut d, &xm, &um, &mut fm).unwrap();
            for i in 0..8 {
                fd[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        let scale = fd.amax();
        let err_a = (a - fd.columns(0, 8)).amax();
        let err_b = (b - fd.columns(8, 1)).amax();
        assert!(
            err_a < 1e-6 * scale && err_b < 1e-6 * scale,
            "{err_a} {err_b}"
        );
    }
}

/// The tip position includes the tip's shortening `u(L) = -1/2 delta^T G(L) delta`, and the
/// point outputs are unchanged.
#[test]
fn second_order_tip_position_is_shortened() {
    let (a, b) = (
        link(3, true, [0.0, 0.0], 0.0, 0.0),
        link(3, false, [0.0, 0.0], 0.0, 0.0),
    );
    let q = [0.4, 0.2, -0.03, 0.01];
    let (mut da, mut db) = (a.make_data::<f64>(), b.make_data::<f64>());
    let (mut pa, mut pb) = ([0.0; 2], [0.0; 2]);
    a.output(&mut da, OutputKind::TipPosition, &q, &mut pa);
    b.output(&mut db, OutputKind::TipPosition, &q, &mut pb);
    let g = a.modal().slope_gram();
    let mut u = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            u -= 0.5 * q[i + 1] * g[(i, j)] * q[j + 1];
        }
    }
    let e1 = [q[0].sin(), -q[0].cos()];
    assert!((pa[0] - pb[0] - u * e1[0]).abs() < 1e-15);
    assert!((pa[1] - pb[1] - u * e1[1]).abs() < 1e-15);
    let (mut ya, mut yb) = ([0.0], [0.0]);
    a.output(&mut da, OutputKind::Point(1.0), &q, &mut ya);
    b.output(&mut db, OutputKind::Point(1.0), &q, &mut yb);
    assert_eq!(ya, yb);
}

/// Length of a polyline (m).
fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
        .sum()
}

/// The drawn shape of the second-order link: its last point is the `tip_position` output (the
/// shortened tip), and its centreline keeps the link's length. The beam is inextensible; with
/// the shortening `u' = -w'^2/2` the arc length of `(x + u(x), w(x))` is
/// `int sqrt((1 + u')^2 + w'^2) = L + 1/8 int w'^4 + O(w'^8)`, without it
/// `L + 1/2 int w'^2 - 1/8 int w'^4 + O(w'^6)`: an independent check of `u(x)` along the
/// whole link (not only at the tip). At this state (tip deflection 0.31 m, |w'| up to 0.6)
/// the shortened drawing's excess length is 1.471 mm against 1/8 int w'^4 = 1.473 mm (0.1 %;
/// bound 1 %), and 49.11 mm without it against the expansion's 49.03 mm (the next term,
/// 1/16 int w'^6, is 0.06 of 1/8 int w'^4; bound 0.1). 4001 points: chord error
/// `O(h^2 w''^2) ~ 1e-8 m`.
#[test]
fn second_order_deformed_shape_keeps_the_length() {
    let (a, b) = (
        link(3, true, [0.0, 0.0], 0.0, 0.0),
        link(3, false, [0.0, 0.0], 0.0, 0.0),
    );
    let q = [0.4, 0.2, -0.03, 0.01];
    let (drawn, plain) = (a.deformed_shape(&q, 4001), b.deformed_shape(&q, 4001));
    let mut tip = [0.0; 2];
    a.output(
        &mut a.make_data::<f64>(),
        OutputKind::TipPosition,
        &q,
        &mut tip,
    );
    // The output's u(L) uses the modal data's G(L) (the continuum shapes' quadrature), the
    // drawing the interpolated shapes' exact integral: they agree to ~1e-10 of u (measured
    // 5e-12 m here), far below what a plot shows.
    let last = drawn[drawn.len() - 1];
    assert!(
        (last[0] - tip[0]).abs() < 1e-10 && (last[1] - tip[1]).abs() < 1e-10,
        "{last:?} vs {tip:?}"
    );
    // int w'^2 and int w'^4 by composite Gauss (5 points on 200 intervals).
    let modal = a.modal();
    let quad = Quadrature::composite(0.0, L, 5, 200);
    let (mut w2, mut w4) = (0.0, 0.0);
    for (&x, &wq) in quad.nodes.iter().zip(&quad.weights) {
        let slope: f64 = (0..3).map(|i| modal.mode_at(i, x).1 * q[i + 1]).sum();
        w2 += wq * slope * slope;
        w4 += wq * slope.powi(4);
    }
    let (with_shortening, without) = (polyline_length(&drawn) - L, polyline_length(&plain) - L);
    let predicted_with = w4 / 8.0;
    let predicted_without = w2 / 2.0 - w4 / 8.0;
    assert!(
        (with_shortening / predicted_with - 1.0).abs() < 0.01,
        "{with_shortening} vs {predicted_with}"
    );
    assert!(
        (without - predicted_without).abs() < 0.1 * predicted_with,
        "{without} vs {predicted_without}"
    );
    assert!(with_shortening < 0.05 * without);
    // Every point but the hub moves along the link, towards the hub.
    let e1 = [q[0].sin(), -q[0].cos()];
    for (p, r) in drawn.iter().zip(&plain).skip(1) {
        assert!((p[0] - r[0]) * e1[0] + (p[1] - r[1]) * e1[1] < 0.0);
    }
}

/// Bad combinations are refused with the field named: `second_order` without centrifugal
/// stiffening, and explicit modal data of a non-uniform beam.
#[test]
fn second_order_invalid_combinations_are_reported() {
    let p = FlexibleLinkParams {
        centrifugal_stiffening: false,
        second_order: true,
        ..Default::default()
    };
    let e = FlexibleLink::new(modal(3, 0.0), p).unwrap_err();
    assert_eq!(e.field, "second_order");
    let mut parts = modal(3, 0.0).parts().clone();
    parts.inertia *= 1.1;
    let md = ModalData::from_parts(parts).unwrap();
    let p = FlexibleLinkParams {
        second_order: true,
        ..Default::default()
    };
    let e = FlexibleLink::new(md, p).unwrap_err();
    assert_eq!(e.field, "second_order");
    assert!(e.to_string().contains("uniform"), "{e}");
}
