//! The single flexible link's fast forward dynamics (Schur complement on the hub row with the
//! constant modal block solved once) against the dense Cholesky path it replaces in the hot
//! loop: the same accelerations to rounding, the same dual-number derivatives, the same error
//! classes.
#![allow(clippy::needless_range_loop)]

use crate::support::SplitMix;
use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::error::ModelError;
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::flexible_link_fast::UNROLLED_MODES;
use flexcore::Mechanism;
use num_dual::Dual64;

fn link(n: usize, stiffening: bool, gravity: [f64; 2]) -> FlexibleLink {
    let ratios: Vec<f64> = (0..n).map(|i| 0.01 + 0.005 * i as f64).collect();
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(
            n,
            BoundaryCondition::ClampedMass {
                mass: 0.1,
                inertia: 0.004,
            },
            0.0,
        )
        .unwrap()
        .with_damping_ratios(&ratios)
        .unwrap();
    let mut p = FlexibleLinkParams {
        hub_inertia: 0.1,
        tip_mass: 0.1,
        tip_inertia: 0.004,
        gravity,
        hub_friction: 0.2,
        ..Default::default()
    };
    p.centrifugal_stiffening = stiffening;
    FlexibleLink::new(md, p).unwrap()
}

/// A state in the small-deflection range (tip deflection up to ~10 % of the length) with hub
/// speeds up to 6 rad/s.
fn state(rng: &mut SplitMix, n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..=n)
        .map(|i| match i {
            0 => rng.uniform(-4.0, 4.0),
            _ => rng.uniform(-0.05, 0.05) / i as f64,
        })
        .collect();
    let qd = (0..=n)
        .map(|i| match i {
            0 => rng.uniform(-6.0, 6.0),
            _ => rng.uniform(-2.0, 2.0),
        })
        .collect();
    (q, qd)
}

/// Both solves are backward stable on a mass matrix whose condition number is below 1e4 here,
/// and the fast path's `sin_cos` differs from `sin`/`cos` by at most an ulp, so the
/// accelerations agree to rounding: 2.2e-14 of the largest at worst over these states. The bound
/// 1e-12 leaves a margin of 50 and still fails for any wrong term (the smallest term of `h`,
/// the hub friction, is ~1e-3 of the total).
#[test]
fn fast_path_equals_the_dense_solve() {
    let mut rng = SplitMix::new(19);
    let mut worst: f64 = 0.0;
    for n in 0..=UNROLLED_MODES + 2 {
        for stiffening in [false, true] {
            for gravity in [[0.0, 0.0], [0.0, -9.81], [2.5, -9.81]] {
                let model = link(n, stiffening, gravity);
                assert!(model.fast_path().is_some(), "n = {n}");
                let mut data = model.make_data::<f64>();
                let (mut fast, mut dense) = (vec![0.0; n + 1], vec![0.0; n + 1]);
                for _ in 0..40 {
                    let (q, qd) = state(&mut rng, n);
                    let u = [rng.uniform(-5.0, 5.0)];
                    model
                        .forward_dynamics(&mut data, &q, &qd, &u, &mut fast)
                        .unwrap();
                    model
                        .forward_dynamics_dense(&mut data, &q, &qd, &u, &mut dense)
                        .unwrap();
                    let scale = dense.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                    for i in 0..=n {
                        let d = (fast[i] - dense[i]).abs() / scale;
                        worst = worst.max(d);
                        assert!(d < 1e-12, "n {n} stiff {stiffening} q {q:?} [{i}]: {d:e}");
                    }
                }
            }
        }
    }
    eprintln!("fast vs dense: largest difference {worst:e} of the largest acceleration");
}

/// Dual numbers through the fast path give the derivative of the dense path (the linearization
/// and the implicit integrator's Jacobian see the same model either way).
#[test]
fn fast_path_derivatives_equal_the_dense_ones() {
    let mut rng = SplitMix::new(23);
    for n in [1, 3, UNROLLED_MODES, UNROLLED_MODES + 3] {
        let model = link(n, true, [1.0, -9.81]);
        let mut data = model.make_data::<Dual64>();
        for k in 0..2 * (n + 1) {
            let (q, qd) = state(&mut rng, n);
            let seed = |v: &[f64], off: usize| -> Vec<Dual64> {
                v.iter()
                    .enumerate()
                    .map(|(i, &x)| Dual64::new(x, if i + off == k { 1.0 } else { 0.0 }))
                    .collect()
            };
            let (q, qd) = (seed(&q, 0), seed(&qd, n + 1));
            let u = [Dual64::new(0.7, 0.0)];
            let (mut fast, mut dense) = (
                vec![Dual64::new(0.0, 0.0); n + 1],
                vec![Dual64::new(0.0, 0.0); n + 1],
            );
            model
                .forward_dynamics(&mut data, &q, &qd, &u, &mut fast)
                .unwrap();
            model
                .forward_dynamics_dense(&mut data, &q, &qd, &u, &mut dense)
                .unwrap();
            let scale = dense.iter().fold(1.0_f64, |m, v| m.max(v.eps.abs()));
            for i in 0..=n {
                let d = (fast[i].eps - dense[i].eps).abs() / scale;
                assert!(d < 1e-10, "n {n} d/dx[{k}] of qdd[{i}]: {d:e}");
            }
        }
    }
}

/// A state that overflowed is `NonFinite`; a deflection that makes the stiffened `Phi` turn
/// `M` indefinite is `MassMatrixNotPositiveDefinite`, on both paths.
#[test]
fn fast_path_reports_the_dense_paths_errors() {
    let n = 3;
    let model = link(n, true, [0.0, -9.81]);
    let mut data = model.make_data::<f64>();
    let mut qdd = vec![0.0; n + 1];
    let qd = vec![0.1; n + 1];
    for bad in [f64::NAN, f64::INFINITY, 1e300] {
        let q = [0.3, bad, 0.0, 0.0];
        for dense in [false, true] {
            let r = if dense {
                model.forward_dynamics_dense(&mut data, &q, &qd, &[0.0], &mut qdd)
            } else {
                model.forward_dynamics(&mut data, &q, &qd, &[0.0], &mut qdd)
            };
            assert_eq!(r, Err(ModelError::NonFinite), "q[1] = {bad}, dense {dense}");
        }
    }
    let r = model.forward_dynamics(&mut data, &[0.3; 4], &[f64::NAN; 4], &[0.0], &mut qdd);
    assert_eq!(r, Err(ModelError::NonFinite));
    // The stiffened `Phi` is negative along the third mode (its centrifugal stiffness exceeds
    // its modal mass), so `M` stops being positive definite at a finite deflection of it:
    // grow it until the dense path says so.
    let mut found = false;
    for step in 1..200 {
        let a = 0.1 * step as f64;
        let q = [0.0, 0.0, 0.0, a];
        let dense = model.forward_dynamics_dense(&mut data, &q, &qd, &[0.0], &mut qdd);
        let fast = model.forward_dynamics(&mut data, &q, &qd, &[0.0], &mut qdd);
        if dense == Err(ModelError::MassMatrixNotPositiveDefinite) {
            assert_eq!(fast, dense, "deflection {a}");
            found = true;
            break;
        }
        assert!(fast.is_ok() && dense.is_ok(), "deflection {a}");
    }
    assert!(found, "the stiffened model never lost definiteness");
}
