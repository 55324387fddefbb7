//! Backstepping: the seed's sketch on the seed Acrobot (link 2 converges, link 1 leaves along
//! its zero dynamics), and full backstepping on the flexible-joint arm (converges, V monotone).

use crate::support::{config, run, SplitMix};
use flexcore::control::{
    wrap_angle, FlexibleJointBackstepping, FlexibleJointParams, SeedBackstepping,
};
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::model::{Energy, Mechanism, OutputKind};
use flexcore::rollout::StatusCode;
use flexcore::{ModelError, Real};
use nalgebra::DMatrix;
use std::f64::consts::PI;

fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let num: f64 = t.iter().zip(y).map(|(a, b)| (a - mt) * (b - my)).sum();
    let den: f64 = t.iter().map(|a| (a - mt) * (a - mt)).sum();
    num / den
}

/// The seed's design from `theta = (pi + 1e-6, 1e-4)` at rest, `k = (1, 1, 10, 10)`.
///
/// Prediction: `(e3, e4)` obeys `e3' = e4 - k3 e3`, `e4' = -e3 - k4 e4` (eigenvalues
/// `-10 +- i`), so link 2 settles within ~1 s; then `theta2 = 0` and link 1 follows the zero
/// dynamics of the output `theta2`: `M11(0) phi1'' = -G1`, i.e. `20 phi1'' = 160 sin phi1`, rate
/// `sqrt(8) = 2.828 /s`. (Not the `sqrt(80/12) = 2.582 /s` of the seed's `12 th2'' - 80 th2 = 0`:
/// that is the zero dynamics of the output `theta1`, shown in `control_pfl.rs`.)
/// Checks: `max(|e3|, |e4|)` falls from 1e-3 to below 1e-5 by 1 s, and from 1.5 s on stays below
/// 1 % of `|phi1|` (the residue is the zero-order hold: between samples the held torque no
/// longer imposes `theta2'' = v` exactly, an error that grows with link 1's motion); the growth rate of
/// `log |phi1|` fitted over `|phi1|` in `[1e-3, 5e-2]` (after 1.5 s) within 1 % of `sqrt(8)`
/// (the nonlinearity `sin phi1 / phi1` changes the rate by < 0.05 % there, the decaying mode
/// `exp(-2.83 t)` by less), and more than 5 % away from 2.582; `V` grows.
#[test]
fn seed_backstepping_stabilizes_link2_while_link1_leaves_along_its_zero_dynamics() {
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = SeedBackstepping::new(arm.clone(), 1.0, 1.0, 10.0, 10.0).unwrap();
    let dt = 1e-3;
    let x0 = [PI + 1e-6, 1e-4, 0.0, 0.0];
    let b = run(&arm, &ctrl, &x0, &config(dt, 4000, 1, 1), Some(1));
    let (mut ts, mut ls) = (vec![], vec![]);
    let mut e34_max: f64 = 0.0;
    let mut e34_at_1s = f64::NAN;
    let mut v_first = None;
    let mut v_last = 0.0;
    for j in 0..b.t {
        let x = b.x_at(0, j);
        if !x[0].is_finite() {
            break;
        }
        let t = j as f64 * dt;
        let phi1 = wrap_angle(x[0] - PI);
        if phi1.abs() > 0.05 {
            break;
        }
        let e = ctrl.errors(x);
        let v = ctrl.lyapunov(x);
        v_first.get_or_insert(v);
        v_last = v;
        if (t - 1.0).abs() < 0.5 * dt {
            e34_at_1s = e[2].abs().max(e[3].abs());
        }
        if t >= 1.5 {
            e34_max = e34_max.max(e[2].abs().max(e[3].abs()) / phi1.abs());
            if phi1.abs() >= 1e-3 {
                ts.push(t);
                ls.push(phi1.abs().ln());
            }
        }
    }
    let rate = slope(&ts, &ls);
    let (link1, seed_zd) = (8.0_f64.sqrt(), (80.0_f64 / 12.0).sqrt());
    println!(
        "seed backstepping: max(|e3|, |e4|) at 1 s = {e34_at_1s:.2e} (1e-3 at 0 s); after 1.5 s \
         max(|e3|, |e4|) / |theta1 - pi| = {e34_max:.2e}; |theta1 - pi| grows at \
         {rate:.4} /s over {} samples (theta2-output zero dynamics sqrt(8) = {link1:.4}, seed's \
         theta1-output value {seed_zd:.4}); V {:.3e} -> {v_last:.3e}",
        ts.len(),
        v_first.unwrap()
    );
    assert!(ts.len() > 100);
    assert!(e34_at_1s < 1e-5);
    assert!(e34_max < 1e-2);
    assert!((rate / link1 - 1.0).abs() < 0.01);
    assert!((rate / seed_zd - 1.0).abs() > 0.05);
    assert!(
        v_last > v_first.unwrap(),
        "V = sum e_i^2/2 is not a Lyapunov function here"
    );
}

/// Spong's single-link flexible-joint arm, written here for the test (the library's own model
/// lives on another branch). Coordinates `q = [q1 (link angle), q2 (motor angle)]`, state
/// `x = [q1, q2, q1', q2']`, input the motor torque:
/// `I q1'' + mgl sin q1 + k (q1 - q2) = 0`, `J q2'' - k (q1 - q2) = u`.
struct FlexJoint(FlexibleJointParams);

impl Mechanism for FlexJoint {
    type Data<T: Real> = ();
    fn nq(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn n_joints(&self) -> usize {
        2
    }
    fn make_data<T: Real>(&self) {}
    fn mass_matrix<T: Real>(&self, _: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out.fill(T::zero());
        out[(0, 0)] = T::c(self.0.link_inertia);
        out[(1, 1)] = T::c(self.0.motor_inertia);
    }
    fn bias<T: Real>(&self, _: &mut (), q: &[T], _qd: &[T], out: &mut [T]) {
        let spring = T::c(self.0.stiffness) * (q[0] - q[1]);
        out[0] = T::c(self.0.mgl) * q[0].sin() + spring;
        out[1] = -spring;
    }
    fn input_matrix<T: Real>(&self, _: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out.fill(T::zero());
        out[(1, 0)] = T::one();
    }
    fn forward_dynamics<T: Real>(
        &self,
        d: &mut (),
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let mut h = [T::zero(); 2];
        self.bias(d, q, qd, &mut h);
        qdd[0] = -h[0] / T::c(self.0.link_inertia);
        qdd[1] = (u[0] - h[1]) / T::c(self.0.motor_inertia);
        Ok(())
    }
    fn energy<T: Real>(&self, _: &mut (), q: &[T], qd: &[T]) -> Energy<T> {
        let half = T::c(0.5);
        let s = q[0] - q[1];
        Energy {
            kinetic: half
                * (T::c(self.0.link_inertia) * qd[0] * qd[0]
                    + T::c(self.0.motor_inertia) * qd[1] * qd[1]),
            potential: -T::c(self.0.mgl) * q[0].cos() + half * T::c(self.0.stiffness) * s * s,
        }
    }
    fn dissipated_power<T: Real>(&self, _: &mut (), _q: &[T], _qd: &[T]) -> T {
        T::zero()
    }
    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        matches!(kind, OutputKind::Joint).then_some(2)
    }
    fn output<T: Real>(&self, _: &mut (), _kind: OutputKind, q: &[T], out: &mut [T]) {
        out[..2].copy_from_slice(&q[..2]);
    }
}

/// Parameters chosen for the test: a stiff-ish joint (`k / I = 50 /s^2`, locked-rotor
/// frequency ~7 rad/s) with a light rotor, and gravity (`m g l = 5 N m`).
const PARAMS: FlexibleJointParams = FlexibleJointParams {
    link_inertia: 1.0,
    motor_inertia: 0.1,
    stiffness: 50.0,
    mgl: 5.0,
};

/// 64 initial states (`q1, q2` in `[-1.5, 1.5]` rad, rates in `[-2, 2]` rad/s) to the set point
/// `q1 = 0.5`, gains `c = (2, 3, 4, 5)`, RK4 at 0.1 ms, control every step, 12 s.
/// Checks: every rollout converges (`|x - x_eq| < 1e-6`; `V` decays at least as
/// `exp(-2 min c t) = exp(-48)` from initial values up to ~1e4); `V` is non-increasing at every sample up to rounding
/// (`V_{j+1} <= V_j (1 + 1e-9) + 1e-20`); and `V'` from the closed form `-sum c_i z_i^2`
/// matches a central difference of `V` along the closed-loop vector field to 1e-6 relative
/// (where `V > 1e-6`, so that rounding in `V`, ~1e-16 / h, stays far below).
///
/// Why 0.1 ms: the proof holds for the continuous law; the zero-order hold adds
/// `z4 (u_held - u(t)) / J` to `V'`, of relative size ~ `|u'| dt / (8 J |z|)`. This law is
/// high-gain (`k/I = 50`, `1/J = 10`, and the `z2`-`z3` coupling `b = 50` makes `z` rotate at
/// ~50 rad/s), and at 0.5 ms `V` rose at ~5000 of the 1 M samples (relative rises up to
/// 8e-3); at 0.1 ms the largest step change of `V` is a decrease.
#[test]
fn flexible_joint_backstepping_converges_with_monotone_lyapunov_function() {
    let plant = FlexJoint(PARAMS);
    let r = 0.5;
    let ctrl = FlexibleJointBackstepping::new(PARAMS, [2.0, 3.0, 4.0, 5.0], r).unwrap();
    let x_eq = ctrl.equilibrium();
    let n = 64;
    let mut rng = SplitMix(1987);
    let mut x0 = Vec::with_capacity(4 * n);
    for _ in 0..n {
        x0.extend([
            rng.uniform(-1.5, 1.5),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
        ]);
    }
    let dt: f64 = 1e-4;
    let steps = (12.0 / dt).round() as usize;
    let mut worst_increase: f64 = f64::NEG_INFINITY;
    let mut worst_final: f64 = 0.0;
    let mut worst_rate: f64 = 0.0;
    let mut rises = 0;
    for i in 0..n {
        // One rollout at a time: every sample is recorded (120k x 4 per rollout).
        let b = run(
            &plant,
            &ctrl,
            &x0[4 * i..4 * i + 4],
            &config(dt, steps, 1, 1),
            Some(1),
        );
        assert_eq!(b.status[0].code, StatusCode::Ok);
        let mut v_prev = ctrl.lyapunov(b.x_at(0, 0));
        for j in 1..b.t {
            let x = b.x_at(0, j);
            let v = ctrl.lyapunov(x);
            if v > v_prev * (1.0 + 1e-9) + 1e-20 {
                rises += 1;
            }
            if v_prev > 1e-12 {
                worst_increase = worst_increase.max((v - v_prev) / v_prev);
            }
            v_prev = v;
            if j % 997 == 0 && v > 1e-6 {
                // Exact V' along the closed loop: finite-free check with the plant's dynamics.
                let u = [ctrl.torque(x)];
                let mut qdd = [0.0; 2];
                plant
                    .forward_dynamics(&mut (), &x[..2], &x[2..], &u, &mut qdd)
                    .unwrap();
                let f = [x[2], x[3], qdd[0], qdd[1]];
                let h = 1e-6;
                let xp: Vec<f64> = (0..4).map(|k| x[k] + h * f[k]).collect();
                let xm: Vec<f64> = (0..4).map(|k| x[k] - h * f[k]).collect();
                let vdot_num = (ctrl.lyapunov(&xp) - ctrl.lyapunov(&xm)) / (2.0 * h);
                let vdot = ctrl.lyapunov_rate(x);
                worst_rate = worst_rate.max((vdot_num - vdot).abs() / vdot.abs());
            }
        }
        let xf = b.final_state(0);
        let d = (0..4).map(|k| (xf[k] - x_eq[k]).abs()).fold(0.0, f64::max);
        worst_final = worst_final.max(d);
    }
    println!(
        "flexible-joint backstepping: {n} rollouts, max final |x - x_eq| = {worst_final:.2e}, \
         largest relative step change of V = {worst_increase:.3e} (negative = decrease), \
         max rel. |V'_numeric - (-sum c z^2)| = {worst_rate:.2e}"
    );
    assert_eq!(rises, 0, "V rose at {rises} samples");
    assert!(worst_final < 1e-6);
    assert!(worst_rate < 1e-6);
}
