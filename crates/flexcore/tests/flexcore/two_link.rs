//! The closed-form two-link arm against the seed text, conservation laws and convergence.

use crate::support::SplitMix;
use flexcore::control::{StateFeedback, ZeroInput};
use flexcore::integrate::{DopriOptions, Integrator, IntegratorKind};
use flexcore::linearize::{energy_rate, state_jacobians};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{run_batch, BatchOutput, RolloutConfig, RolloutStatus};
use flexcore::{Mechanism, ModelError};
use nalgebra::DMatrix;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicUsize};

fn seed_arm() -> TwoLinkArm {
    TwoLinkArm::new(TwoLinkParams::seed()).unwrap()
}

#[test]
fn mass_matrix_is_spd_everywhere() {
    let mut rng = SplitMix(1);
    for params in [
        TwoLinkParams::seed(),
        TwoLinkParams::spong1995(),
        TwoLinkParams::gymnasium_acrobot(),
    ] {
        let arm = TwoLinkArm::new(params).unwrap();
        let mut m = DMatrix::zeros(2, 2);
        for _ in 0..1000 {
            let q = [rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)];
            arm.mass_matrix(&mut (), &q, &mut m);
            assert_eq!(m[(0, 1)], m[(1, 0)]);
            let eig = m.clone().symmetric_eigenvalues();
            assert!(eig.iter().all(|&e| e > 0.0), "M not SPD at {q:?}: {eig}");
        }
    }
}

#[test]
fn reproduces_the_seed_m_c_g_with_upright_angles() {
    // The seed's G holds for angles from the upright (docs/design.md, slip 1): phi = theta - (pi, 0).
    let arm = seed_arm();
    let mut rng = SplitMix(2);
    let mut m = DMatrix::zeros(2, 2);
    let mut h = [0.0; 2];
    for _ in 0..200 {
        let phi = [rng.uniform(-PI, PI), rng.uniform(-PI, PI)];
        let w = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let q = [phi[0] + PI, phi[1]];
        arm.mass_matrix(&mut (), &q, &mut m);
        arm.bias(&mut (), &q, &w, &mut h);
        let c2 = phi[1].cos();
        let s2 = phi[1].sin();
        let seed_m = [[12.0 + 8.0 * c2, 8.0 + 4.0 * c2], [8.0 + 4.0 * c2, 8.0]];
        let seed_c = [
            -4.0 * w[1] * (2.0 * w[0] + w[1]) * s2,
            4.0 * w[0] * w[0] * s2,
        ];
        let seed_g = [
            -80.0 * (phi[0].sin() + (phi[0] + phi[1]).sin()),
            -80.0 * (phi[0] + phi[1]).sin(),
        ];
        for i in 0..2 {
            for j in 0..2 {
                assert!((m[(i, j)] - seed_m[i][j]).abs() < 1e-12);
            }
            // 1e-12 relative to the terms' size (up to ~200 N m).
            assert!((h[i] - seed_c[i] - seed_g[i]).abs() < 1e-12 * 200.0, "h{i}");
        }
    }
}

fn integrate(
    arm: &TwoLinkArm,
    kind: IntegratorKind,
    x0: [f64; 4],
    dt: f64,
    t_end: f64,
) -> [f64; 4] {
    let mut integ = Integrator::new(kind, 2, 4);
    let mut x = x0;
    let u = [0.0];
    let mut rhs = |s: &[f64], d: &mut [f64]| arm.state_derivative(&mut (), s, &u, d);
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        integ.advance(&mut rhs, &mut x, dt).unwrap();
    }
    x
}

fn total_energy(arm: &TwoLinkArm, x: &[f64]) -> f64 {
    arm.energy(&mut (), &x[..2], &x[2..]).total()
}

/// A chaotic swinging motion: large angles, energy well above the lower equilibria.
const SWING: [f64; 4] = [1.2, -0.7, 0.5, 1.5];

#[test]
fn energy_is_conserved_rk4() {
    for params in [TwoLinkParams::seed(), TwoLinkParams::spong1995()] {
        let arm = TwoLinkArm::new(params).unwrap();
        let e0 = total_energy(&arm, &SWING);
        let x = integrate(&arm, IntegratorKind::Rk4, SWING, 1e-3, 10.0);
        // Relative to the energy scale |E0| (the sum of kinetic and potential magnitudes).
        let scale = e0
            .abs()
            .max(arm.energy(&mut (), &SWING[..2], &SWING[2..]).kinetic);
        let drift = (total_energy(&arm, &x) - e0).abs() / scale;
        assert!(drift < 1e-6, "RK4 energy drift {drift:e}");
    }
}

#[test]
fn energy_is_conserved_dopri() {
    let arm = seed_arm();
    let kind = IntegratorKind::DormandPrince(DopriOptions {
        rtol: 1e-10,
        atol: 1e-10,
        max_steps: 100_000,
    });
    let e0 = total_energy(&arm, &SWING);
    let x = integrate(&arm, kind, SWING, 0.01, 10.0);
    let drift = (total_energy(&arm, &x) - e0).abs() / e0.abs();
    assert!(drift < 1e-8, "Dormand-Prince energy drift {drift:e}");
}

#[test]
fn observed_convergence_orders() {
    let arm = seed_arm();
    let x0 = [PI - 0.3, 0.4, 0.0, 0.0];
    let t_end = 1.0;
    let reference = integrate(
        &arm,
        IntegratorKind::DormandPrince(DopriOptions {
            rtol: 1e-13,
            atol: 1e-13,
            max_steps: 1_000_000,
        }),
        x0,
        0.01,
        t_end,
    );
    let err = |kind, dt| {
        let x = integrate(&arm, kind, x0, dt, t_end);
        x.iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    // Least-squares slope of log(error) against log(dt) over a factor 8 in dt.
    let slope = |kind, dts: &[f64]| {
        let pts: Vec<(f64, f64)> = dts
            .iter()
            .map(|&dt| (dt.ln(), err(kind, dt).ln()))
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>()
    };
    let euler = slope(IntegratorKind::Euler, &[1e-4, 2e-4, 4e-4, 8e-4]);
    let semi = slope(IntegratorKind::SemiImplicitEuler, &[1e-4, 2e-4, 4e-4, 8e-4]);
    let rk4 = slope(IntegratorKind::Rk4, &[2.5e-3, 5e-3, 1e-2, 2e-2]);
    // Asymptotic slopes are 1, 1, 4; the tolerance 0.1 covers the pre-asymptotic curvature.
    assert!((euler - 1.0).abs() < 0.1, "Euler order {euler}");
    assert!((semi - 1.0).abs() < 0.1, "semi-implicit Euler order {semi}");
    assert!((rk4 - 4.0).abs() < 0.1, "RK4 order {rk4}");
}

#[test]
fn power_balance_with_friction_and_input() {
    let mut params = TwoLinkParams::spong1995();
    params.b1 = 0.3;
    params.b2 = 0.2;
    params.actuated = [true, true];
    let arm = TwoLinkArm::new(params).unwrap();
    let mut rng = SplitMix(3);
    for _ in 0..100 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let u = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let de_dt = energy_rate(&arm, &x, &u).unwrap();
        let input_power = x[2] * u[0] + x[3] * u[1];
        let loss = arm.dissipated_power(&mut (), &x[..2], &x[2..]);
        let expected = input_power - loss;
        // Exact derivative (dual numbers) of exact model terms: agreement to rounding.
        assert!(
            (de_dt - expected).abs() < 1e-10 * (1.0 + expected.abs()),
            "{de_dt} vs {expected}"
        );
    }
}

#[test]
fn seed_linearization_at_upright() {
    // By hand (docs/derivations): M(0) = [[20, 12], [12, 8]], dG/dphi = -80 [[2, 1], [1, 1]],
    // so qdd = M^-1 (80 [[2, 1], [1, 1]] phi + [0, 1] tau).
    let arm = seed_arm();
    let (a, b) = state_jacobians(&arm, &[PI, 0.0, 0.0, 0.0], &[0.0]).unwrap();
    let m = nalgebra::Matrix2::new(20.0, 12.0, 12.0, 8.0);
    let minv = m.try_inverse().unwrap();
    let k = minv * nalgebra::Matrix2::new(160.0, 80.0, 80.0, 80.0);
    let bq = minv * nalgebra::Vector2::new(0.0, 1.0);
    for i in 0..2 {
        for j in 0..2 {
            assert!((a[(2 + i, j)] - k[(i, j)]).abs() < 1e-12);
            assert!((a[(2 + i, 2 + j)]).abs() < 1e-15);
            assert!((a[(i, 2 + j)] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
        }
        assert!((b[(2 + i, 0)] - bq[i]).abs() < 1e-12);
    }
}

#[test]
fn invalid_parameters_are_named() {
    let mut p = TwoLinkParams::seed();
    p.m1 = -1.0;
    let err = TwoLinkArm::new(p).unwrap_err();
    assert_eq!(err.field, "m1");
    let mut p = TwoLinkParams::seed();
    p.l2 = f64::NAN;
    assert_eq!(TwoLinkArm::new(p).unwrap_err().field, "l2");
    let mut p = TwoLinkParams::seed();
    p.actuated = [false, false];
    assert_eq!(TwoLinkArm::new(p).unwrap_err().field, "actuated");
}

#[test]
fn forward_dynamics_rejects_non_finite_state() {
    let arm = seed_arm();
    let mut qdd = [0.0; 2];
    let r = arm.forward_dynamics(&mut (), &[0.0, f64::NAN], &[0.0, 0.0], &[0.0], &mut qdd);
    // Refused, and (issue 13 item 9) as a numerical blow-up, not as an indefinite matrix.
    assert_eq!(r, Err(ModelError::NonFinite));
}

fn lqr_like_batch(threads: Option<usize>, n: usize) -> (Vec<f64>, Vec<RolloutStatus>) {
    let arm = seed_arm();
    // A stabilising gain for the seed Acrobot at the upright (LQR, Q = I, R = 1, computed with
    // python-control; only its stabilising property matters here).
    let k = vec![-1603.62265789, -801.82695089, -561.28164764, -320.70926785];
    let ctrl = StateFeedback::new(
        4,
        1,
        k,
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.0],
        vec![f64::NEG_INFINITY],
        vec![f64::INFINITY],
        vec![false; 4],
    )
    .unwrap();
    let mut rng = SplitMix(4);
    let x0: Vec<f64> = (0..n)
        .flat_map(|_| {
            [
                PI + rng.uniform(-0.05, 0.05),
                rng.uniform(-0.05, 0.05),
                0.0,
                0.0,
            ]
        })
        .collect();
    let cfg = RolloutConfig::new(0.002, 500, IntegratorKind::Rk4);
    let t = cfg.n_records();
    let mut x = vec![0.0; n * t * 4];
    let mut u = vec![0.0; n * t];
    let mut xf = vec![0.0; n * 4];
    let mut st = vec![RolloutStatus::OK; n];
    run_batch(
        &[arm],
        &ctrl,
        &x0,
        &cfg,
        BatchOutput {
            x: &mut x,
            u: &mut u,
            x_final: &mut xf,
            status: &mut st,
        },
        threads,
        &AtomicBool::new(false),
        &AtomicUsize::new(0),
    )
    .unwrap();
    (x, st)
}

#[test]
fn batch_is_bit_identical_across_thread_counts() {
    let (a, sa) = lqr_like_batch(Some(1), 37);
    let (b, sb) = lqr_like_batch(Some(2), 37);
    let (c, sc) = lqr_like_batch(Some(3), 37);
    assert_eq!(sa, sb);
    assert_eq!(sa, sc);
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
    assert!(a.iter().zip(&c).all(|(p, q)| p.to_bits() == q.to_bits()));
}

#[test]
fn zero_input_batch_conserves_energy_per_rollout() {
    let arm = seed_arm();
    let ctrl = ZeroInput::new(4, 1);
    let x0 = [SWING, [0.1, 0.2, 0.0, 0.0]].concat();
    let cfg = RolloutConfig::new(1e-3, 2000, IntegratorKind::Rk4);
    let t = cfg.n_records();
    let mut x = vec![0.0; 2 * t * 4];
    let mut u = vec![0.0; 2 * t];
    let mut xf = vec![0.0; 8];
    let mut st = vec![RolloutStatus::OK; 2];
    run_batch(
        std::slice::from_ref(&arm),
        &ctrl,
        &x0,
        &cfg,
        BatchOutput {
            x: &mut x,
            u: &mut u,
            x_final: &mut xf,
            status: &mut st,
        },
        None,
        &AtomicBool::new(false),
        &AtomicUsize::new(0),
    )
    .unwrap();
    for i in 0..2 {
        let e0 = total_energy(&arm, &x0[i * 4..i * 4 + 4]);
        let e1 = total_energy(&arm, &xf[i * 4..i * 4 + 4]);
        assert!((e1 - e0).abs() < 1e-7 * e0.abs().max(1.0));
        // The last record is the final state.
        assert_eq!(
            &x[(i * t + t - 1) * 4..(i * t + t) * 4],
            &xf[i * 4..i * 4 + 4]
        );
        assert_eq!(&x[i * t * 4..i * t * 4 + 4], &x0[i * 4..i * 4 + 4]);
    }
}
