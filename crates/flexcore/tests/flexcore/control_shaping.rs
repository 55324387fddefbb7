//! ZV / ZVD input shapers (Singer & Seering 1990): residual vibration of a lightly damped mode
//! driven by shaped and unshaped steps, and the sensitivity curve against the closed form.

use flexcore::control::{Reference, Shaper};
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Residual-vibration envelope of `x'' + 2 zeta w x' + w^2 x = w^2 r(t)` at time `t_end`, for the
/// reference `r` (a unit step, shaped or not), from rest. Exact propagation (matrix
/// exponential per step of a piecewise-constant input); `dt` divides the shaper's impulse
/// times so `r` is constant on every step (evaluated at the step midpoint).
fn residual(reference: &Reference, w: f64, zeta: f64, dt: f64, t_end: f64) -> f64 {
    let mut aug = DMatrix::zeros(3, 3);
    aug[(0, 1)] = 1.0;
    aug[(1, 0)] = -w * w;
    aug[(1, 1)] = -2.0 * zeta * w;
    aug[(1, 2)] = w * w;
    let e = (aug * dt).exp();
    let (mut x, mut v) = (0.0, 0.0);
    let steps = (t_end / dt).round() as usize;
    let (mut q, mut qd, mut qdd) = ([0.0], [0.0], [0.0]);
    for k in 0..steps {
        reference.eval((k as f64 + 0.5) * dt, &mut q, &mut qd, &mut qdd);
        let r = q[0];
        let xn = e[(0, 0)] * x + e[(0, 1)] * v + e[(0, 2)] * r;
        let vn = e[(1, 0)] * x + e[(1, 1)] * v + e[(1, 2)] * r;
        (x, v) = (xn, vn);
    }
    // Envelope of the damped oscillation about the final value 1.
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let d = x - 1.0;
    (d * d + ((v + zeta * w * d) / wd).powi(2)).sqrt()
}

fn step() -> Reference {
    Reference::step(vec![0.0], vec![1.0], 0.0).unwrap()
}

/// Mode at 1 Hz with 2 % damping. Tolerances: at the nominal frequency the ZV-shaped residual
/// must be at least 10x smaller than the unshaped one (it is zero in exact arithmetic;
/// measured ~1e-14); away from it the simulated ratio, times `exp(-zeta omega t_N)`, must equal
/// the shaper's `residual_vibration` to 1e-9 (both are exact; the difference is rounding over ~10^4
/// propagation steps).
#[test]
fn zv_cuts_residual_vibration_at_the_nominal_frequency() {
    let (wn, zeta) = (2.0 * PI, 0.02);
    let zv = Shaper::zv(wn, zeta).unwrap();
    let t2 = zv.times()[1];
    let dt = t2 / 500.0;
    let t_end = t2 + 3.0;
    let shaped = Reference::shaped(step(), zv.clone());
    let unshaped_res = residual(&step(), wn, zeta, dt, t_end);
    let shaped_res = residual(&shaped, wn, zeta, dt, t_end);
    println!(
        "ZV at nominal: unshaped residual {unshaped_res:.4}, shaped {shaped_res:.3e}, cut {:.2e}x",
        unshaped_res / shaped_res
    );
    assert!(unshaped_res / shaped_res >= 10.0);
    for ratio in [0.8, 0.9, 1.1, 1.25] {
        let w = ratio * wn;
        // Equal-time ratio times the unshaped decay over the shaper's delay (Singer & Seering
        // normalise by the unshaped amplitude at onset, see `control::shaping`).
        let sim = residual(&shaped, w, zeta, dt, t_end) / residual(&step(), w, zeta, dt, t_end)
            * (-zeta * w * t2).exp();
        let v = zv.residual_vibration(w, zeta);
        println!("  omega/omega_n = {ratio}: simulated V = {sim:.6}, formula V = {v:.6}");
        assert!((sim - v).abs() < 1e-9);
    }
    // ZVD: also zero at nominal, and flatter: smaller residual at 10 % frequency error.
    let zvd = Shaper::zvd(wn, zeta).unwrap();
    let shaped_d = Reference::shaped(step(), zvd.clone());
    let t_end_d = zvd.duration() + 3.0;
    let r_d = residual(&shaped_d, wn, zeta, dt, t_end_d) / residual(&step(), wn, zeta, dt, t_end_d);
    assert!(r_d < 1e-9);
    assert!(zvd.residual_vibration(1.1 * wn, zeta) < 0.25 * zv.residual_vibration(1.1 * wn, zeta));
}

/// Closed form of the ZV shaper's sensitivity for a plant with the design damping `zeta`:
/// with `K = exp(-zeta pi / sqrt(1 - zeta^2))` and `r = omega / omega_n`,
/// `V(r) = sqrt(K^(2r) + 2 K^(1+r) cos(r pi) + K^2) / (1 + K)`; for `zeta = 0`,
/// `V = |cos(pi r / 2)|`. Tolerance 1e-12 (same quantity, two algebraic forms).
#[test]
fn zv_sensitivity_matches_the_closed_form() {
    let wn = 3.0;
    let ratios: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    for zeta in [0.0, 0.02, 0.1, 0.3] {
        let zv = Shaper::zv(wn, zeta).unwrap();
        let curve = zv.sensitivity(wn, zeta, &ratios);
        let k = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
        for (r, v) in ratios.iter().zip(&curve) {
            let closed = (k.powf(2.0 * r) + 2.0 * k.powf(1.0 + r) * (r * PI).cos() + k * k).sqrt()
                / (1.0 + k);
            assert!(
                (v - closed).abs() < 1e-12,
                "zeta {zeta}, r {r}: {v} vs {closed}"
            );
            if zeta == 0.0 {
                assert!((v - (PI * r / 2.0).cos().abs()).abs() < 1e-12);
            }
        }
    }
    // Amplitudes and times as Singer & Seering give them, undamped case.
    let zv = Shaper::zv(wn, 0.0).unwrap();
    assert_eq!(zv.amplitudes(), &[0.5, 0.5]);
    assert!((zv.times()[1] - PI / wn).abs() < 1e-15);
    let zvd = Shaper::zvd(wn, 0.0).unwrap();
    assert_eq!(zvd.amplitudes(), &[0.25, 0.5, 0.25]);
}

#[test]
fn bad_shaper_parameters_name_the_field() {
    assert_eq!(Shaper::zv(-1.0, 0.1).unwrap_err().field, "omega_n");
    assert_eq!(Shaper::zv(1.0, 1.0).unwrap_err().field, "zeta");
    assert_eq!(Shaper::zvd(f64::NAN, 0.1).unwrap_err().field, "omega_n");
    assert_eq!(
        Shaper::new(vec![0.5, 0.6], vec![0.0, 1.0])
            .unwrap_err()
            .field,
        "amplitudes"
    );
    assert_eq!(
        Shaper::new(vec![0.5, 0.5], vec![0.0, -1.0])
            .unwrap_err()
            .field,
        "times[1]"
    );
}
