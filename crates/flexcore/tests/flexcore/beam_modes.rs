//! Uniform-beam roots, mode shapes and modal integrals.
#![allow(clippy::needless_range_loop)]

use flexcore::beam::quadrature::{gauss_legendre, Quadrature};
use flexcore::beam::roots::{clamped_free_roots, clamped_mass_characteristic};
use flexcore::beam::{BoundaryCondition, ModalData, UniformBeam};
use std::f64::consts::PI;

fn beam() -> UniformBeam {
    UniformBeam::new(1.3, 2.1, 17.0).unwrap()
}

/// Tabulated cantilever roots (Blevins, 5 significant digits): the tolerance is the table's
/// rounding, 5e-5.
#[test]
fn cantilever_roots_match_tables_and_asymptotics() {
    let r = clamped_free_roots(12);
    for (got, want) in r
        .iter()
        .zip([1.87510, 4.69409, 7.85476, 10.99554, 14.13717])
    {
        assert!((got - want).abs() < 5e-5, "{got} vs {want}");
    }
    // From cos(beta) = -1/cosh(beta): beta_i = (2i-1) pi/2 + eps_i, eps_i = (-1)^(i+1) 2 exp(-beta)
    // to first order; the neglected term is O(eps_i^2) < 1e-8 from mode 4 on.
    for (i, b) in r.iter().enumerate() {
        let asym = (2.0 * i as f64 + 1.0) * PI / 2.0;
        let predicted = 2.0 * (-1.0_f64).powi(i as i32) * (-asym).exp();
        if i >= 3 {
            assert!(
                (b - asym - predicted).abs() < 1e-8,
                "mode {}: {b} {asym}",
                i + 1
            );
        }
    }
}

/// The roots zero the closed-form characteristic function to rounding, and the shapes built from
/// them satisfy *both* tip conditions (only one is used to build them): this cross-checks the
/// closed-form determinant against the stable-basis boundary rows. Tolerance 1e-10: rounding of
/// O(beta^4)-scaled terms.
#[test]
fn clamped_mass_shapes_satisfy_both_tip_conditions() {
    let b = beam();
    for &(m_p, j_p) in &[(0.0, 0.0), (0.5, 0.0), (0.0, 0.02), (3.0, 0.1), (50.0, 5.0)] {
        let bc = BoundaryCondition::ClampedMass {
            mass: m_p,
            inertia: j_p,
        };
        let (mu, mu_j) = (
            m_p / (b.linear_density * b.length),
            j_p / (b.linear_density * b.length.powi(3)),
        );
        for m in b.modes(10, bc).unwrap() {
            assert!(clamped_mass_characteristic(m.beta, mu, mu_j).abs() < 1e-12);
            let [r1, r2] = m.tip_residuals(mu, mu_j);
            assert!(
                r1.abs() < 1e-10 && r2.abs() < 1e-10,
                "m_p {m_p} j_p {j_p} beta {}: {r1} {r2}",
                m.beta
            );
            // Clamped root.
            let [v0, s0, _, _] = m.eval(0.0);
            assert!(v0.abs() < 1e-13 && s0.abs() < 1e-13 * m.beta / b.length);
        }
    }
}

/// Gauss-Legendre: exact for degree 2n-1, and the default composite rule integrates the
/// mode-10 scale oscillation `cos(63 x)` on [0, 1] to rounding.
#[test]
fn quadrature_is_exact_where_it_must_be() {
    let (x, w) = gauss_legendre(20);
    let int: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(38)).sum();
    assert!((int - 2.0 / 39.0).abs() < 1e-15);
    let q = Quadrature::for_beam(1.0);
    let got = q.integrate(|x| (63.0 * x).cos());
    assert!((got - 63.0_f64.sin() / 63.0).abs() < 1e-15);
}

fn orthogonality_error(d: &ModalData, m_p: f64, j_p: f64, rho_l: f64) -> (f64, f64) {
    let m = d.loaded_modal_mass(m_p, j_p);
    let k = d.modal_stiffness();
    let w = d.frequencies();
    let n = d.n_modes();
    let mut e_m: f64 = 0.0;
    let mut e_k: f64 = 0.0;
    for i in 0..n {
        for j in 0..n {
            let want = if i == j { rho_l } else { 0.0 };
            e_m = e_m.max((m[(i, j)] - want).abs() / rho_l);
            let want_k = if i == j { w[i] * w[i] * rho_l } else { 0.0 };
            e_k = e_k.max((k[(i, j)] - want_k).abs() / (w[i] * w[j] * rho_l));
        }
    }
    (e_m, e_k)
}

/// Mass orthonormality (to `rho L`) and `K_ii = omega_i^2 M_ii`, `K_ij = 0` for 10 modes,
/// with and without tip load. Tolerance 1e-10 (quadrature error is ~1e-20; what remains is
/// rounding, amplified by the cancellation of `O(1)` terms, ~1e-13 measured).
#[test]
fn modes_one_to_ten_are_orthogonal() {
    let b = beam();
    let rho_l = b.linear_density * b.length;
    for &(m_p, j_p) in &[(0.0, 0.0), (0.7, 0.0), (0.7, 0.03), (20.0, 1.0)] {
        let bc = if m_p == 0.0 {
            BoundaryCondition::ClampedFree
        } else {
            BoundaryCondition::ClampedMass {
                mass: m_p,
                inertia: j_p,
            }
        };
        let d = b.modal_data(10, bc, 0.0).unwrap();
        let (e_m, e_k) = orthogonality_error(&d, m_p, j_p, rho_l);
        println!("tip ({m_p}, {j_p}): max |M - rho L I| / rho L = {e_m:.2e}, K error = {e_k:.2e}");
        assert!(e_m < 1e-10 && e_k < 1e-10);
    }
}

/// Integral identities from the beam equation `EI phi'''' = rho omega^2 phi` integrated by
/// parts (independent of the quadrature): `int rho phi + m_p phi(L) = -EI phi'''(0) / omega^2`,
/// `int rho x phi + m_p L phi(L) + J_p phi'(L) = EI phi''(0) / omega^2`; and for the cantilever
/// `|phi(L)| = 2`. Tolerance 1e-11 relative.
#[test]
fn modal_integrals_match_boundary_identities() {
    let b = beam();
    let (l, ei) = (b.length, b.flexural_rigidity);
    for &(m_p, j_p) in &[(0.0, 0.0), (0.9, 0.05)] {
        let bc = BoundaryCondition::ClampedMass {
            mass: m_p,
            inertia: j_p,
        };
        let d = b.modal_data(10, bc, 0.0).unwrap();
        let modes = b.modes(10, bc).unwrap();
        for (i, m) in modes.iter().enumerate() {
            let w2 = d.frequencies()[i].powi(2);
            let [_, _, c0, t0] = m.eval(0.0);
            let lhs1 = d.modal_integral()[i] + m_p * d.tip_deflection()[i];
            let lhs2 = d.modal_first_moment()[i]
                + m_p * l * d.tip_deflection()[i]
                + j_p * d.tip_slope()[i];
            let scale = d.mass() * l;
            assert!(
                (lhs1 + ei * t0 / w2).abs() < 1e-11 * scale,
                "mode {i}: {lhs1} {}",
                -ei * t0 / w2
            );
            assert!(
                (lhs2 - ei * c0 / w2).abs() < 1e-11 * scale,
                "mode {i}: {lhs2} {}",
                ei * c0 / w2
            );
            if m_p == 0.0 {
                assert!((d.tip_deflection()[i] - 2.0).abs() < 1e-11);
            }
        }
    }
}

/// Hermite interpolation of the node tables reproduces the exact shapes, mode 10 included.
/// Values relative to `|phi(L)| = 2`, slopes relative to `2 beta / L`. The cubic Hermite error
/// is `O((beta h)^4)` in values and `O((beta h)^3)` in slopes; the default grid has
/// `beta h <= 1/8`, giving bounds `~ (1/8)^4 / 384 ~ 1e-6` and `~ (1/8)^3 / 24 ~ 2e-5`.
#[test]
fn hermite_interpolation_is_accurate() {
    let b = beam();
    let d = b
        .modal_data(10, BoundaryCondition::ClampedFree, 0.0)
        .unwrap();
    let modes = b.modes(10, BoundaryCondition::ClampedFree).unwrap();
    let (mut worst_v, mut worst_s): (f64, f64) = (0.0, 0.0);
    for (i, m) in modes.iter().enumerate() {
        for k in 0..=997 {
            let x = b.length * k as f64 / 997.0;
            let (v, s) = d.mode_at(i, x);
            let [v0, s0, _, _] = m.eval(x);
            worst_v = worst_v.max((v - v0).abs() / 2.0);
            worst_s = worst_s.max((s - s0).abs() * b.length / (2.0 * m.beta));
        }
    }
    println!("worst Hermite error (relative): values {worst_v:.2e}, slopes {worst_s:.2e}");
    assert!(worst_v < 2e-6 && worst_s < 2e-5);
    let delta = [0.01, -0.002, 0.0005];
    let w = d.deflection_at(b.length, &delta);
    let direct: f64 = (0..3).map(|i| d.tip_deflection()[i] * delta[i]).sum();
    assert!((w - direct).abs() < 1e-15);
}

#[test]
fn invalid_parameters_are_reported() {
    assert_eq!(UniformBeam::new(0.0, 1.0, 1.0).unwrap_err().field, "length");
    assert_eq!(
        UniformBeam::new(1.0, -1.0, 1.0).unwrap_err().field,
        "linear_density"
    );
    assert_eq!(
        UniformBeam::new(1.0, 1.0, f64::NAN).unwrap_err().field,
        "flexural_rigidity"
    );
    let b = beam();
    assert!(b
        .modal_data(
            3,
            BoundaryCondition::ClampedMass {
                mass: -1.0,
                inertia: 0.0
            },
            0.0
        )
        .is_err());
    assert!(b
        .modal_data(3, BoundaryCondition::ClampedFree, -0.1)
        .is_err());
    assert!(b
        .modal_data(41, BoundaryCondition::ClampedFree, 0.0)
        .is_err());
    // from_parts: a NaN and a shape error.
    let good = b
        .modal_data(2, BoundaryCondition::ClampedFree, 0.0)
        .unwrap();
    let mut p = good.parts().clone();
    p.modal_integral[1] = f64::NAN;
    assert_eq!(
        ModalData::from_parts(p).unwrap_err().field,
        "modal_integral[1]"
    );
    let mut p = good.parts().clone();
    p.tip_slope.push(1.0);
    assert_eq!(ModalData::from_parts(p).unwrap_err().field, "tip_slope");
    let mut p = good.parts().clone();
    p.modal_mass[(0, 1)] += 1.0;
    assert!(ModalData::from_parts(p).is_err());
    let mut p = good.parts().clone();
    p.nodes[3] = p.nodes[2];
    assert_eq!(ModalData::from_parts(p).unwrap_err().field, "nodes[3]");
    // Zero modes is valid (a rigid link in modal form).
    assert_eq!(
        b.modal_data(0, BoundaryCondition::ClampedFree, 0.0)
            .unwrap()
            .n_modes(),
        0
    );
}

/// Why the stable basis: the textbook cantilever shape
/// `cosh - cos - sigma (sinh - sin)`, `sigma = (cosh + cos) / (sinh + sin)`, evaluated in double
/// precision, drifts from the stable one by `~ eps e^beta` (cancellation of two `e^beta / 2`
/// terms): negligible at mode 2, visible at mode 6 and large at mode 10. The stable shapes are
/// orthonormal to 1e-13 at all ten modes (see above); this test documents the loss (measured,
/// printed) and asserts it is above 1e-9 at mode 10 so the comparison stays meaningful.
#[test]
fn textbook_form_loses_accuracy_at_high_modes() {
    let b = beam();
    let l = b.length;
    let modes = b.modes(10, BoundaryCondition::ClampedFree).unwrap();
    let mut errors = Vec::new();
    for m in &modes {
        let beta = m.beta;
        let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
        let mut worst: f64 = 0.0;
        for k in 0..=400 {
            let z = beta * k as f64 / 400.0;
            let textbook = z.cosh() - z.cos() - sigma * (z.sinh() - z.sin());
            // Same sign convention (phi(L) > 0): the textbook tip value is 2 (-1)^(i+1).
            let sign = if (beta.cosh() - beta.cos() - sigma * (beta.sinh() - beta.sin())) > 0.0 {
                1.0
            } else {
                -1.0
            };
            worst = worst.max((sign * textbook - m.eval(l * k as f64 / 400.0)[0]).abs());
        }
        errors.push(worst);
    }
    let shown: Vec<String> = errors.iter().map(|e| format!("{e:.1e}")).collect();
    println!("max |textbook - stable| per mode: {}", shown.join(" "));
    assert!(errors[1] < 1e-12);
    assert!(errors[9] > 1e-9);
}
