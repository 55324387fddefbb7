//! The closed-form single flexible link: frequencies against the exact hub-pinned beam,
//! mass-matrix properties, power balance, parameter errors.
#![allow(clippy::needless_range_loop)]

use crate::support::{
    generalized_eigenvalues, power_balance, symmetric_positive_definite, SplitMix,
};
use flexcore::beam::{BoundaryCondition, ModalData, UniformBeam};
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::{Mechanism, OutputKind};
use nalgebra::{DMatrix, Matrix4};

const L: f64 = 1.0;
const RHO: f64 = 1.0;
const EI: f64 = 10.0;
const JH: f64 = 0.1;
const MP: f64 = 0.1;
const JP: f64 = 0.005;

fn params() -> FlexibleLinkParams {
    FlexibleLinkParams {
        hub_inertia: JH,
        tip_mass: MP,
        tip_inertia: JP,
        gravity: [0.0, 0.0],
        ..Default::default()
    }
}

fn modal(n: usize, bc: BoundaryCondition) -> ModalData {
    UniformBeam::new(L, RHO, EI)
        .unwrap()
        .modal_data(n, bc, 0.0)
        .unwrap()
}

/// The hub-pinned determinant of the `flexible_link` module docs, rows scaled by
/// `1 / (1 + k_h)`, `1 / (1 + k)`, `1 / (1 + m)` (positive factors: roots unchanged).
fn hub_pinned_determinant(beta: f64, jh: f64, mp: f64, jp: f64) -> f64 {
    let (mu_h, mu, mu_j) = (
        jh / (RHO * L.powi(3)),
        mp / (RHO * L),
        jp / (RHO * L.powi(3)),
    );
    let (s, c) = beta.sin_cos();
    let e = (-beta).exp();
    let (kh, k, m) = (mu_h * beta.powi(3), mu_j * beta.powi(3), mu * beta);
    #[rustfmt::skip]
    let a = Matrix4::new(
        1.0, 0.0, 1.0, e,
        -1.0 / (1.0 + kh), kh / (1.0 + kh), (1.0 - kh) / (1.0 + kh), e,
        (-c + k * s) / (1.0 + k), (-s - k * c) / (1.0 + k), e, (1.0 - k) / (1.0 + k),
        (s + m * c) / (1.0 + m), (-c + m * s) / (1.0 + m), e * (m - 1.0) / (1.0 + m), 1.0,
    );
    a.determinant()
}

/// First `n` exact hub-pinned frequencies (rad/s): scan `beta` from 0.05 (the root at 0 is the
/// rigid-body mode) with step 0.005, bisect each sign change to 1e-14.
fn exact_frequencies(n: usize, jh: f64, mp: f64, jp: f64) -> Vec<f64> {
    let f = |b: f64| hub_pinned_determinant(b, jh, mp, jp);
    let mut out = Vec::new();
    let mut a = 0.05;
    while out.len() < n {
        let b = a + 0.005;
        if f(a) * f(b) < 0.0 {
            let (mut lo, mut hi) = (a, b);
            while hi - lo > 1e-14 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let beta = 0.5 * (lo + hi);
            out.push((beta / L).powi(2) * (EI / RHO).sqrt());
        }
        a = b;
    }
    out
}

/// Flexible frequencies of the model linearized at theta = 0 (zero gravity): generalized
/// eigenvalues of `diag(0, K)` and `M(0)`, the rigid-body zero dropped.
fn model_frequencies(link: &FlexibleLink) -> Vec<f64> {
    let nq = link.nq();
    let mut d = link.make_data::<f64>();
    let mut m = DMatrix::zeros(nq, nq);
    link.mass_matrix(&mut d, &vec![0.0; nq], &mut m);
    let mut k = DMatrix::zeros(nq, nq);
    k.view_mut((1, 1), (nq - 1, nq - 1))
        .copy_from(link.modal().modal_stiffness());
    generalized_eigenvalues(&k, &m)[1..]
        .iter()
        .map(|l| l.sqrt())
        .collect()
}

/// Sanity of the exact solver itself: with `J_h -> inf` the hub-pinned determinant must give the
/// clamped-mass roots, and with no payload and `J_h = 0` the pinned-free roots 3.9266, 7.0686
/// (tabulated, 5 digits).
#[test]
fn exact_solver_reproduces_limits() {
    let huge = 1e12;
    let clamped = UniformBeam::new(L, RHO, EI)
        .unwrap()
        .modal_data(
            3,
            BoundaryCondition::ClampedMass {
                mass: MP,
                inertia: JP,
            },
            0.0,
        )
        .unwrap();
    let w = exact_frequencies(3, huge, MP, JP);
    for i in 0..3 {
        assert!(
            (w[i] / clamped.frequencies()[i] - 1.0).abs() < 1e-9,
            "{} {}",
            w[i],
            clamped.frequencies()[i]
        );
    }
    let w = exact_frequencies(2, 0.0, 0.0, 0.0);
    for (wi, beta) in w.iter().zip([3.92660, 7.06858]) {
        // Two-sided: the pinned-free roots beta_n L of tan(beta L) = tanh(beta L).
        assert!(((wi / (EI / RHO).sqrt()).sqrt() - beta).abs() < 5e-5);
    }
}

/// Relative errors of the first `k` model frequencies against the exact ones, for 1..=10 modes.
fn convergence(bc: BoundaryCondition, p: FlexibleLinkParams, exact: &[f64]) -> Vec<Vec<f64>> {
    let mut prev = vec![f64::INFINITY; exact.len()];
    (1..=10)
        .map(|n| {
            let link = FlexibleLink::new(modal(n, bc), p).unwrap();
            let w = model_frequencies(&link);
            let errs: Vec<f64> = (0..n.min(exact.len()))
                .map(|i| w[i] / exact[i] - 1.0)
                .collect();
            let shown: Vec<String> = errs.iter().map(|e| format!("{e:.3e}")).collect();
            println!("  {bc:?} n = {n:2}: relative errors {}", shown.join(" "));
            for i in 0..errs.len() {
                // Rayleigh-Ritz: from above (rounding margin 1e-12) and monotone in n.
                assert!(errs[i] > -1e-12, "below the exact value");
                assert!(w[i] <= prev[i] * (1.0 + 1e-12), "not monotone");
                prev[i] = w[i];
            }
            errs
        })
        .collect()
}

/// Assumed-modes frequencies converge monotonically from above (Rayleigh-Ritz) to the exact
/// hub-pinned ones. For the docs/design.md example link (hub 0.1, tip mass 0.1, no tip inertia) five
/// clamped-free modes give the first frequency within 0.1 % and the second within 1 %.
///
/// A tip *rotary* inertia is different: clamped-free shapes have `phi''(L) = 0`, but the exact
/// modes carry a tip moment `EI phi''(L) = J_p omega^2 phi'(L)`, so the expansion converges
/// slowly (measured: mode 2 still 1 % high with 10 modes for `J_p = 0.005`). Shapes from the
/// clamped-mass problem with the same payload fix this; with them the same bounds hold.
#[test]
fn linearized_frequencies_converge_to_hub_pinned_beam() {
    let p0 = FlexibleLinkParams {
        tip_inertia: 0.0,
        ..params()
    };
    let exact = exact_frequencies(4, JH, MP, 0.0);
    println!("hub {JH}, tip mass {MP}, no tip inertia: exact {exact:.6?} rad/s");
    let e = convergence(BoundaryCondition::ClampedFree, p0, &exact);
    assert!(
        e[4][0] < 1e-3 && e[4][1] < 1e-2,
        "5 clamped-free modes: {:?}",
        e[4]
    );
    let e = convergence(
        BoundaryCondition::ClampedMass {
            mass: MP,
            inertia: 0.0,
        },
        p0,
        &exact,
    );
    assert!(e[4][0] < 1e-3 && e[4][1] < 1e-2);

    let exact = exact_frequencies(4, JH, MP, JP);
    println!("hub {JH}, tip mass {MP}, tip inertia {JP}: exact {exact:.6?} rad/s");
    let e = convergence(BoundaryCondition::ClampedFree, params(), &exact);
    assert!(e[9][0] < 1e-3 && e[9][1] < 2e-2);
    let e = convergence(
        BoundaryCondition::ClampedMass {
            mass: MP,
            inertia: JP,
        },
        params(),
        &exact,
    );
    assert!(
        e[4][0] < 1e-3 && e[4][1] < 1e-2,
        "5 clamped-mass modes: {:?}",
        e[4]
    );
}

fn random_state(rng: &mut SplitMix, n: usize) -> (Vec<f64>, Vec<f64>) {
    // Small-deflection range: tip deflection up to ~10 % of L (modal coordinates in metres,
    // |phi_i(L)| ~ 2 for the cantilever scaling).
    let q: Vec<f64> = (0..=n)
        .map(|i| {
            if i == 0 {
                rng.uniform(-3.0, 3.0)
            } else {
                rng.uniform(-0.05, 0.05) / i as f64
            }
        })
        .collect();
    let qd: Vec<f64> = (0..=n).map(|_| rng.uniform(-2.0, 2.0)).collect();
    (q, qd)
}

/// `M(q)` symmetric to rounding and positive definite at random states (Cholesky succeeds).
#[test]
fn mass_matrix_is_spd() {
    let mut rng = SplitMix::new(7);
    for stiff in [false, true] {
        let p = FlexibleLinkParams {
            centrifugal_stiffening: stiff,
            ..params()
        };
        let link = FlexibleLink::new(modal(5, BoundaryCondition::ClampedFree), p).unwrap();
        let mut d = link.make_data::<f64>();
        let mut m = DMatrix::zeros(6, 6);
        for _ in 0..200 {
            let (q, _) = random_state(&mut rng, 5);
            link.mass_matrix(&mut d, &q, &mut m);
            let (asym, pd) = symmetric_positive_definite(&m);
            assert!(
                asym == 0.0 && pd,
                "stiff {stiff} asym {asym} pd {pd} q {q:?}"
            );
        }
    }
}

/// `dE/dt = qdot^T B u - P_diss` at random states with gravity, damping, friction and a torque;
/// `dE/dt` is exact (dual numbers), so the tolerance is rounding: 1e-10 relative to the largest
/// power term.
#[test]
fn power_balance_holds() {
    let mut rng = SplitMix::new(11);
    for stiff in [false, true] {
        let p = FlexibleLinkParams {
            gravity: [0.0, -9.81],
            hub_friction: 0.3,
            centrifugal_stiffening: stiff,
            ..params()
        };
        let md = modal(4, BoundaryCondition::ClampedFree)
            .with_damping_ratios(&[0.01, 0.02, 0.03, 0.04])
            .unwrap();
        let link = FlexibleLink::new(md, p).unwrap();
        for _ in 0..50 {
            let (q, qd) = random_state(&mut rng, 4);
            let u = [rng.uniform(-5.0, 5.0)];
            let (de, rhs) = power_balance(&link, &q, &qd, &u);
            assert!(
                (de - rhs).abs() < 1e-10 * (1.0 + rhs.abs()),
                "{de} vs {rhs}"
            );
        }
    }
}

/// Outputs: tip position and tip angle agree with the deformed shape's last point and with the
/// definition `theta + alpha w(L) / L`.
#[test]
fn outputs_are_consistent() {
    let link = FlexibleLink::new(modal(3, BoundaryCondition::ClampedFree), params()).unwrap();
    let q = [0.7, 0.01, -0.003, 0.001];
    let mut d = link.make_data::<f64>();
    let mut tip = [0.0; 2];
    link.output(&mut d, OutputKind::TipPosition, &q, &mut tip);
    let shape = link.deformed_shape(&q, 33);
    assert!((shape[32][0] - tip[0]).abs() < 1e-14 && (shape[32][1] - tip[1]).abs() < 1e-14);
    assert!(shape[0][0].abs() < 1e-15 && shape[0][1].abs() < 1e-15);
    let w_tip: f64 = (0..3)
        .map(|i| link.modal().tip_deflection()[i] * q[i + 1])
        .sum();
    let mut a = [0.0];
    link.output(&mut d, OutputKind::REFLECTED_TIP, &q, &mut a);
    assert!((a[0] - (0.7 - w_tip / L)).abs() < 1e-15);
    // The chord angle of the tip point equals the tip-angle output to first order.
    link.output(&mut d, OutputKind::TIP_ANGLE, &q, &mut a);
    let chord = tip[0].atan2(-tip[1]);
    assert!((chord - a[0]).abs() < 1e-4);
}

#[test]
fn invalid_parameters_are_reported() {
    let md = modal(2, BoundaryCondition::ClampedFree);
    let bad = |p: FlexibleLinkParams| FlexibleLink::new(md.clone(), p).unwrap_err().field;
    assert_eq!(
        bad(FlexibleLinkParams {
            hub_inertia: -1.0,
            ..params()
        }),
        "hub_inertia"
    );
    assert_eq!(
        bad(FlexibleLinkParams {
            tip_mass: f64::NAN,
            ..params()
        }),
        "tip_mass"
    );
    assert_eq!(
        bad(FlexibleLinkParams {
            gravity: [0.0, f64::INFINITY],
            ..params()
        }),
        "gravity[1]"
    );
    assert_eq!(
        bad(FlexibleLinkParams {
            hub_friction: -0.1,
            ..params()
        }),
        "hub_friction"
    );
}

/// `h` equals the bias rebuilt from the energies by Lagrange's equations (exact dual
/// derivatives; independent of the hand-derived Coriolis terms), with and without the
/// centrifugal stiffening. Tolerance 1e-12 relative: rounding only.
#[test]
fn bias_matches_lagrange_equations() {
    let mut rng = SplitMix::new(5);
    for stiff in [false, true] {
        let p = FlexibleLinkParams {
            gravity: [0.0, -9.81],
            hub_friction: 0.2,
            centrifugal_stiffening: stiff,
            ..params()
        };
        let md = modal(3, BoundaryCondition::ClampedFree)
            .with_damping_ratios(&[0.01, 0.02, 0.05])
            .unwrap();
        let link = FlexibleLink::new(md, p).unwrap();
        let mut d = link.make_data::<f64>();
        for _ in 0..50 {
            let (q, qd) = random_state(&mut rng, 3);
            let mut h = vec![0.0; 4];
            link.bias(&mut d, &q, &qd, &mut h);
            let want = crate::support::bias_from_lagrange(&link, &q, &qd);
            assert!(
                crate::support::rel_diff(&h, &want) < 1e-12,
                "{h:?} vs {want:?}"
            );
        }
    }
}

/// With zero modes the link is a rigid pendulum: `J_T thetadd = u - g (S + m_p L) sin theta -
/// b thetadot`, to rounding.
#[test]
fn zero_modes_is_a_rigid_pendulum() {
    let md = modal(0, BoundaryCondition::ClampedFree);
    let p = FlexibleLinkParams {
        gravity: [0.0, -9.81],
        hub_friction: 0.1,
        ..params()
    };
    let link = FlexibleLink::new(md, p).unwrap();
    assert_eq!(link.nq(), 1);
    let mut d = link.make_data::<f64>();
    let mut qdd = [0.0];
    link.forward_dynamics(&mut d, &[0.8], &[1.5], &[0.4], &mut qdd)
        .unwrap();
    let jt = JH + RHO * L.powi(3) / 3.0 + MP * L * L + JP;
    let want = (0.4 - 9.81 * (RHO * L * L / 2.0 + MP * L) * 0.8_f64.sin() - 0.1 * 1.5) / jt;
    assert!((qdd[0] - want).abs() < 1e-14);
}

/// The project's dual-number linearization (`linearize::state_jacobians`) of the link at
/// `x = 0`, zero gravity: `A = [[0, I], [-M^-1 diag(0, K), -M^-1 diag(b, D)]]`,
/// `B = [0; M^-1 e1]`, to 1e-12 (rounding of one Cholesky solve).
#[test]
fn linearization_matches_mass_and_stiffness() {
    use flexcore::linearize::state_jacobians;
    let md = modal(3, BoundaryCondition::ClampedFree)
        .with_damping_ratios(&[0.01, 0.02, 0.03])
        .unwrap();
    let link = FlexibleLink::new(
        md,
        FlexibleLinkParams {
            hub_friction: 0.1,
            ..params()
        },
    )
    .unwrap();
    let (a, b) = state_jacobians(&link, &[0.0; 8], &[0.0]).unwrap();
    let mut d = link.make_data::<f64>();
    let mut m = DMatrix::zeros(4, 4);
    link.mass_matrix(&mut d, &[0.0; 4], &mut m);
    let minv = m.try_inverse().unwrap();
    let mut k = DMatrix::zeros(4, 4);
    k.view_mut((1, 1), (3, 3))
        .copy_from(link.modal().modal_stiffness());
    let mut c = DMatrix::zeros(4, 4);
    c[(0, 0)] = 0.1;
    for (i, di) in link.modal().modal_damping(MP, JP).iter().enumerate() {
        c[(i + 1, i + 1)] = *di;
    }
    let a21 = -&minv * k;
    let a22 = -&minv * c;
    let scale = a21.amax();
    assert!((a.view((4, 0), (4, 4)) - &a21).amax() < 1e-12 * scale);
    assert!((a.view((4, 4), (4, 4)) - &a22).amax() < 1e-12 * scale);
    assert!((a.view((0, 4), (4, 4)) - DMatrix::<f64>::identity(4, 4)).amax() == 0.0);
    assert!((b.view((4, 0), (4, 1)) - minv.column(0)).amax() < 1e-12 * minv.amax());
}

/// Centrifugal stiffening: the one-term Rayleigh estimate of the first flapwise Southwell
/// coefficient of a uniform cantilever, `K_c,11 / M_11`, is 1.1933 (the exact coefficient, with
/// the rotating mode shape, is about 1.17; in-plane, the case of this planar model, the
/// `-thetadot^2 Phi` term subtracts 1).
/// Tolerance 1e-4: the digits of the reference.
#[test]
fn centrifugal_stiffness_gives_southwell_coefficient() {
    let md = modal(1, BoundaryCondition::ClampedFree);
    let kappa = md.centrifugal_stiffness()[(0, 0)] / md.modal_mass()[(0, 0)];
    println!("K_c11 / M11 = {kappa:.6}");
    assert!((kappa - 1.1933).abs() < 1e-4);
}
