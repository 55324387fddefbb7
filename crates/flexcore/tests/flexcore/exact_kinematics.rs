//! The single flexible link's exact inextensible kinematics, `second_order = true` with
//! `exact_kinematics = true`.

use crate::support::{bias_from_lagrange, power_balance, rel_diff, rk4_step, SplitMix};
use flexcore::beam::quadrature::{gauss_legendre, Quadrature};
use flexcore::beam::{BoundaryCondition, ModalData, UniformBeam};
use flexcore::error::ModelError;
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

/// The three variants compared here.
#[derive(Clone, Copy, PartialEq)]
enum Kinematics {
    Linear,
    SecondOrder,
    Exact,
}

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

fn link(n: usize, kind: Kinematics, gravity: [f64; 2], zeta: f64, b: f64) -> FlexibleLink {
    FlexibleLink::new(
        modal(n, zeta),
        FlexibleLinkParams {
            hub_inertia: JH,
            tip_mass: MP,
            tip_inertia: JP,
            gravity,
            hub_friction: b,
            centrifugal_stiffening: true,
            second_order: kind != Kinematics::Linear,
            exact_kinematics: kind == Kinematics::Exact,
        },
    )
    .unwrap()
}

fn exact(n: usize, gravity: [f64; 2], zeta: f64, b: f64) -> FlexibleLink {
    link(n, Kinematics::Exact, gravity, zeta, b)
}

/// Largest `|w'(x)|` of the link at modal coordinates `delta` (201 points).
fn max_slope(modal: &ModalData, delta: &[f64]) -> f64 {
    (0..=200)
        .map(|j| {
            let x = L * j as f64 / 200.0;
            (0..delta.len())
                .map(|i| modal.mode_at(i, x).1 * delta[i])
                .sum::<f64>()
                .abs()
        })
        .fold(0.0, f64::max)
}

/// A large-deflection state: tip deflection up to about 0.3 L with slopes below 0.8 (drawn
/// again until they are), rates of a fast slew.
fn random_state(rng: &mut SplitMix, n: usize) -> (Vec<f64>, Vec<f64>) {
    let shapes = modal(n, 0.0);
    let q = loop {
        let q: Vec<f64> = (0..=n)
            .map(|i| {
                if i == 0 {
                    rng.uniform(-3.0, 3.0)
                } else {
                    rng.uniform(-0.15, 0.15) / (i * i) as f64
                }
            })
            .collect();
        if max_slope(&shapes, &q[1..]) < 0.8 {
            break q;
        }
    };
    let qd = (0..=n)
        .map(|i| rng.uniform(-4.0, 4.0) / (i + 1) as f64)
        .collect();
    (q, qd)
}

/// The kinetic and potential energy of the inextensible link whose point of arc length `x`
/// is at `(x + u(x)) e1 + w(x) e2`, `u = int_0^x (sqrt(1 - w'^2) - 1)`, strain energy
/// `1/2 int EI w''^2 / (1 - w'^2)`, computed independently of the model: exact mode shapes
/// (`UniformBeam::modes`), `u` and `udot` by nested Gauss quadrature at every point, `|rdot|^2`
/// in full.
fn reference_energy(n: usize, gravity: [f64; 2], q: &[f64], qd: &[f64]) -> (f64, f64) {
    let modes = UniformBeam::new(L, RHO, EI)
        .unwrap()
        .modes(n, bc())
        .unwrap();
    let (th, delta) = (q[0], &q[1..]);
    let (thd, deltad) = (qd[0], &qd[1..]);
    let eval = |x: f64| -> [f64; 5] {
        // w, w', wdot, wdot', w''
        let mut r = [0.0; 5];
        for (i, m) in modes.iter().enumerate() {
            let [p, dp, ddp, _] = m.eval(x);
            r[0] += p * delta[i];
            r[1] += dp * delta[i];
            r[2] += p * deltad[i];
            r[3] += dp * deltad[i];
            r[4] += ddp * delta[i];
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
                let c = (1.0 - e[1] * e[1]).sqrt();
                u += 0.5 * h * wi * (c - 1.0);
                ud -= 0.5 * h * wi * e[1] * e[3] / c;
            }
        }
        (u, ud)
    };
    let (e1, e2) = ([th.sin(), -th.cos()], [th.cos(), th.sin()]);
    let g1 = gravity[0] * e1[0] + gravity[1] * e1[1];
    let g2 = gravity[0] * e2[0] + gravity[1] * e2[1];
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
        let e = eval(x);
        potential += 0.5 * EI * w * e[4] * e[4] / (1.0 - e[1] * e[1]);
    }
    let (t, v) = point(L);
    kinetic += MP * t + 0.5 * JH * thd * thd + 0.5 * JP * (thd + eval(L)[3]).powi(2);
    potential += MP * v;
    (kinetic, potential)
}

/// The model's energy is that of the exactly shortened positions and of the exact curvature,
/// computed independently from the exact mode shapes. Tolerance `1e-5` relative, as for the
/// second-order option: the Hermite interpolation of the shapes inside the model's node data
/// (about `1e-6` in slopes and `1e-4` in curvatures for three modes), plus the model's
/// 8-point interpolation of the shortening's remainder inside each panel (the remainder is
/// `O(w'^4)`, a few per cent of the shortening here).
#[test]
fn energy_is_that_of_the_exactly_shortened_beam() {
    let mut rng = SplitMix::new(19);
    let g = [0.0, -9.81];
    for n in [1, 3] {
        let m = exact(n, g, 0.0, 0.0);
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
/// derivatives of `T` and `V`), with gravity, damping and friction. Tolerance `1e-11`
/// relative: rounding of sums over the nodes.
#[test]
fn exact_kinematics_bias_matches_lagrange_equations() {
    let mut rng = SplitMix::new(7);
    for gravity in [[0.0, 0.0], [3.0, -9.81]] {
        let m = exact(3, gravity, 0.02, 0.1);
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
fn exact_kinematics_power_balance_and_spd_mass() {
    let mut rng = SplitMix::new(11);
    let m = exact(3, [0.5, -9.81], 0.02, 0.1);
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
/// deflection (tip about 0.45 m) with the hub spinning at 3 rad/s, horizontal.
fn energy_drift(m: &FlexibleLink, dt: f64) -> (f64, f64) {
    let mut d = m.make_data::<f64>();
    let mut x = vec![0.0, 0.22, -0.01, 0.002, 3.0, 0.0, 0.0, 0.0];
    let energy = |d: &mut _, x: &[f64]| m.energy(d, &x[..4], &x[4..]).total();
    let e0 = energy(&mut d, &x);
    let mut drift: f64 = 0.0;
    for _ in 0..(1.0 / dt).round() as usize {
        rk4_step(m, &mut d, &mut x, &[0.0], dt);
        drift = drift.max((energy(&mut d, &x) - e0).abs());
    }
    (drift, e0)
}

/// Energy conserved (undamped, unforced, horizontal): RK4's drift over 1 s falls as `h^4`
/// (halving the step from 0.5 ms divides it by 16; bound 12) and is below `2e-8 E0` at
/// 0.25 ms: the drift is the integrator's, not the model's.
#[test]
fn exact_kinematics_conserves_energy() {
    let m = exact(3, [0.0, 0.0], 0.0, 0.0);
    let (coarse, e0) = energy_drift(&m, 5e-4);
    let (fine, _) = energy_drift(&m, 2.5e-4);
    println!("E0 = {e0:.6} J, drift {coarse:.3e} (0.5 ms), {fine:.3e} (0.25 ms)");
    assert!(fine < 2e-8 * e0, "drift {fine} of {e0}");
    assert!(coarse / fine > 12.0, "drift ratio {}", coarse / fine);
}

/// Largest difference of the tip deflection `w(L)` (m) between the exact link and the link
/// of kinematics `other` over 0.5 s of free motion from `amplitude` times a fixed state,
/// horizontal.
fn gap(other: Kinematics, amplitude: f64) -> f64 {
    let (a, b) = (
        exact(3, [0.0, 0.0], 0.0, 0.0),
        link(3, other, [0.0, 0.0], 0.0, 0.0),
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

/// At small deflection the exact kinematics reduce to the default model with trajectories
/// that differ by `O(a^3)` (its terms beyond the linear model are cubic in the state in the
/// equations of motion; measured exponent in `[2.9, 3.1]` at `a = 1e-3, 2e-3`), and to the
/// second-order option by `O(a^5)`: the remainders are `O(eps^6)` in the Lagrangian. The
/// exponent against second order is measured at `a = 0.02, 0.04` (tip deflections of 2 and
/// 4 cm; smaller amplitudes put the `a^5` gap under the rounding of the trajectories),
/// bound `[4.8, 5.2]` (the next order adds `O(a^2)` relative).
#[test]
fn exact_kinematics_reduce_to_the_lower_orders_at_small_deflection() {
    let (g1, g2) = (gap(Kinematics::Linear, 1e-3), gap(Kinematics::Linear, 2e-3));
    let exponent = (g2 / g1).log2();
    println!("against the default: gap {g1:.3e} m, {g2:.3e} m: exponent {exponent:.4}");
    assert!((2.9..3.1).contains(&exponent), "exponent {exponent}");
    let (s1, s2) = (
        gap(Kinematics::SecondOrder, 0.02),
        gap(Kinematics::SecondOrder, 0.04),
    );
    let exponent = (s2 / s1).log2();
    println!("against second order: gap {s1:.3e} m, {s2:.3e} m: exponent {exponent:.4}");
    assert!((4.8..5.2).contains(&exponent), "exponent {exponent}");
    assert!(g1 > 0.0 && s1 > 0.0);
}

/// The dual-number Jacobians (`state_jacobians`) equal central finite differences of
/// `state_derivative` at large-deflection states. Tolerance `1e-6` relative to the largest
/// entry: the `O(h^2)` truncation and `O(eps / h)` rounding of differences at `h = 1e-6`.
#[test]
fn exact_kinematics_jacobian_matches_finite_differences() {
    let mut rng = SplitMix::new(23);
    let m = exact(3, [0.0, -9.81], 0.02, 0.05);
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

/// Length of a polyline (m).
fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
        .sum()
}

/// The drawn shape keeps the link's length (the beam is inextensible, and with the exact
/// shortening the arc length of `(x + u(x), w(x))` is `L` exactly): at a state with tip
/// deflection 0.31 m the excess length is below 1e-6 m (chord error of 4001 points,
/// `O(h^2 w''^2)`, about 1e-8 m), against 1.47 mm for the second-order drawing. Its last
/// point is the `tip_position` output, which integrates the shortening's remainder on the
/// model's own nodes: to 1e-7 m (the 8-point interpolation of an `O(w'^4)` remainder).
#[test]
fn exact_kinematics_deformed_shape_keeps_the_length() {
    let (a, b) = (
        exact(3, [0.0, 0.0], 0.0, 0.0),
        link(3, Kinematics::SecondOrder, [0.0, 0.0], 0.0, 0.0),
    );
    let q = [0.4, 0.2, -0.03, 0.01];
    let (drawn, second) = (a.deformed_shape(&q, 4001), b.deformed_shape(&q, 4001));
    let excess = polyline_length(&drawn) - L;
    let excess_second = polyline_length(&second) - L;
    println!("excess length {excess:.3e} m (second order {excess_second:.3e} m)");
    assert!(excess.abs() < 1e-6, "{excess}");
    assert!(excess_second > 1e-3, "{excess_second}");
    let mut tip = [0.0; 2];
    a.output(
        &mut a.make_data::<f64>(),
        OutputKind::TipPosition,
        &q,
        &mut tip,
    );
    let last = drawn[drawn.len() - 1];
    println!("drawn tip {last:?}, output {tip:?}");
    assert!(
        (last[0] - tip[0]).abs() < 1e-7 && (last[1] - tip[1]).abs() < 1e-7,
        "{last:?} vs {tip:?}"
    );
}

/// `exact_kinematics` without `second_order` is refused naming the field; a slope beyond 90
/// degrees (no real shortening) fails the step with a model error, not a panic or a NaN state.
#[test]
fn exact_kinematics_invalid_uses_are_reported() {
    let p = FlexibleLinkParams {
        exact_kinematics: true,
        ..Default::default()
    };
    let e = FlexibleLink::new(modal(3, 0.0), p).unwrap_err();
    assert_eq!(e.field, "exact_kinematics");
    let m = exact(3, [0.0, 0.0], 0.0, 0.0);
    let mut d = m.make_data::<f64>();
    let x = [0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut f = [0.0; 8];
    let r = m.state_derivative(&mut d, &x, &[0.0], &mut f);
    assert_eq!(r, Err(ModelError::NonFinite));
}
