//! Luenberger observer with output feedback on a linear two-mass plant: exact discretization,
//! convergence, and reproducible, thread-count-independent measurement noise.

use crate::support::{config, lqr, max_real_eig, row_major, run};
use flexcore::control::{
    counter_gaussian, Controller, ControllerInstance, LuenbergerObserver, ObserverSpec,
};
use flexcore::integrate::IntegratorKind;
use flexcore::model::{Energy, Mechanism, OutputKind};
use flexcore::rollout::{run_one, RolloutSlot, RolloutStatus, StatusCode, Stepper};
use flexcore::{ModelError, Real};
use nalgebra::{DMatrix, DVector};
use std::sync::atomic::AtomicBool;

/// Two masses on a line joined by a spring and damper, force on mass 1 (a rigid mode plus one
/// lightly damped flexible mode at sqrt(k (1/m1 + 1/m2)) = 7.7 rad/s). `q = [p1, p2]` (m).
struct TwoMass {
    m: [f64; 2],
    k: f64,
    c: f64,
}

const PLANT: TwoMass = TwoMass {
    m: [1.0, 0.5],
    k: 20.0,
    c: 0.05,
};

impl Mechanism for TwoMass {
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
        out[(0, 0)] = T::c(self.m[0]);
        out[(1, 1)] = T::c(self.m[1]);
    }
    fn bias<T: Real>(&self, _: &mut (), q: &[T], qd: &[T], out: &mut [T]) {
        let f = T::c(self.k) * (q[0] - q[1]) + T::c(self.c) * (qd[0] - qd[1]);
        out[0] = f;
        out[1] = -f;
    }
    fn input_matrix<T: Real>(&self, _: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out.fill(T::zero());
        out[(0, 0)] = T::one();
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
        qdd[0] = (u[0] - h[0]) / T::c(self.m[0]);
        qdd[1] = -h[1] / T::c(self.m[1]);
        Ok(())
    }
    fn energy<T: Real>(&self, _: &mut (), q: &[T], qd: &[T]) -> Energy<T> {
        let half = T::c(0.5);
        let s = q[0] - q[1];
        Energy {
            kinetic: half * (T::c(self.m[0]) * qd[0] * qd[0] + T::c(self.m[1]) * qd[1] * qd[1]),
            potential: half * T::c(self.k) * s * s,
        }
    }
    fn dissipated_power<T: Real>(&self, _: &mut (), _q: &[T], qd: &[T]) -> T {
        let v = qd[0] - qd[1];
        T::c(self.c) * v * v
    }
    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        matches!(kind, OutputKind::Joint).then_some(2)
    }
    fn output<T: Real>(&self, _: &mut (), _kind: OutputKind, q: &[T], out: &mut [T]) {
        out[..2].copy_from_slice(&q[..2]);
    }
}

/// `(A, B, C, K, L)`.
type Design = (
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
);

/// `(A, B, C)` of the plant (it is linear: `flexcore::linearize` gives them exactly) with
/// `y = p2` (non-collocated), LQR `K` (`Q = I`, `R = 0.1`) and observer gain `L` from the dual
/// Riccati equation (`Qo = 100 I`, `Ro = 1e-4`), so that `A - BK` and `A - LC` are Hurwitz.
fn design() -> Design {
    let (a, b) = flexcore::linearize::state_jacobians(&PLANT, &[0.0; 4], &[0.0]).unwrap();
    let c = DMatrix::from_row_slice(1, 4, &[0.0, 1.0, 0.0, 0.0]);
    let (k, _) = lqr(
        &a,
        &b,
        &DMatrix::identity(4, 4),
        &DMatrix::from_element(1, 1, 0.1),
    );
    let (lt, _) = lqr(
        &a.transpose(),
        &c.transpose(),
        &(DMatrix::identity(4, 4) * 100.0),
        &DMatrix::from_element(1, 1, 1e-4),
    );
    let l = lt.transpose();
    let (sk, sl) = (max_real_eig(&(&a - &b * &k)), max_real_eig(&(&a - &l * &c)));
    println!("spectral abscissa: A - BK {sk:.3}, A - LC {sl:.3}");
    assert!(sk < -0.1 && sl < -0.1);
    (a, b, c, k, l)
}

const DT: f64 = 1e-3;
const CONTROL_EVERY: usize = 5; // control period 5 ms, five integration steps

fn spec(noise: f64) -> ObserverSpec {
    let (a, b, c, k, l) = design();
    let mut s = ObserverSpec::full_order(
        4,
        1,
        1,
        row_major(&a),
        row_major(&b),
        row_major(&c),
        row_major(&l),
        row_major(&k),
        DT * CONTROL_EVERY as f64,
    );
    s.noise_std = vec![noise];
    s.seed = 42;
    s
}

/// One period of the instance equals RK4 (10^4 substeps) of the observer ODE with `u`, `y`
/// held: tolerance 1e-12 (RK4's error at h = 5e-7 s is ~(h |A - LC|)^4 ~ 1e-18 relative).
#[test]
fn observer_is_discretized_exactly() {
    let (a, b, c, k, l) = design();
    let obs = LuenbergerObserver::new(spec(0.0)).unwrap();
    let mut inst = obs.make_instance();
    let x = [0.2, -0.1, 0.3, 0.05];
    inst.reset(0, &x);
    let mut u = [0.0];
    inst.control(0, 0.0, &x, &mut u); // xhat0 = 0 -> u = 0, xhat jumps by Gamma_y y
    let xhat1 = DVector::from_column_slice(inst.estimate());
    inst.control(1, 0.005, &x, &mut u);
    let u1 = -(&k * &xhat1)[0];
    assert!((u[0] - u1).abs() < 1e-15);
    let y = (&c * DVector::from_column_slice(&x))[0];
    let f = |z: &DVector<f64>| &a * z + &b * u1 + &l * (y - (&c * z)[0]);
    let (mut z, n) = (xhat1.clone(), 10_000);
    let h = 0.005 / n as f64;
    for _ in 0..n {
        let k1 = f(&z);
        let k2 = f(&(&z + &k1 * (h / 2.0)));
        let k3 = f(&(&z + &k2 * (h / 2.0)));
        let k4 = f(&(&z + &k3 * h));
        z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    let err = (DVector::from_column_slice(inst.estimate()) - z).amax();
    println!("one period: |xhat_exact_discretization - xhat_rk4| = {err:.2e}");
    assert!(err < 1e-12);
}

/// Output feedback from `x0 = (0.5, 0.3, 0, 0)` with a zero initial estimate, no noise, 25 s:
/// the plant and the estimate both converge (tolerance 1e-6; the slowest poles of `A - BK` and
/// `A - LC` have real parts -1.07 and -1.00 /s, and at 15 s 4.6e-6 was left, so 25 s leaves
/// ~2e-10 times a transient gain).
#[test]
fn output_feedback_converges_on_a_linear_plant() {
    let obs = LuenbergerObserver::new(spec(0.0)).unwrap();
    let mut inst = obs.make_instance();
    let mut cfg = config(DT, 25_000, 0, CONTROL_EVERY);
    cfg.integrator = IntegratorKind::Rk4;
    let mut stepper = Stepper::new(&PLANT, cfg.integrator);
    let (mut x, mut u, mut scratch) = (vec![0.0; 4], vec![0.0; 1], vec![0.0; 4]);
    let mut x_final = vec![0.0; 4];
    let mut status = RolloutStatus::OK;
    let x0 = [0.5, 0.3, 0.0, 0.0];
    run_one(
        &mut stepper,
        &mut inst,
        &cfg,
        0,
        &x0,
        RolloutSlot {
            x: &mut [],
            u: &mut [],
            x_final: &mut x_final,
            status: &mut status,
            y: &mut [],
        },
        &mut x,
        &mut u,
        &mut scratch,
        &AtomicBool::new(false),
    );
    assert_eq!(status.code, StatusCode::Ok);
    let xf = x_final.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let est = inst.estimate().iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    println!("output feedback after 25 s: max |x| = {xf:.2e}, max |xhat| = {est:.2e}");
    assert!(xf < 1e-6 && est < 1e-6);

    // Mid-course (10 s, state still ~1e-4) the estimate has locked on: the estimation error
    // has fallen below 1e-3 of its initial 0.58 (slowest observer pole -1.0 /s: e^-10 = 4.5e-5).
    // After the final call the estimate predicts one period ahead, an O(T |xdot|) offset.
    let mut inst = obs.make_instance();
    let cfg3 = config(DT, 10_000, 0, CONTROL_EVERY);
    let mut status = RolloutStatus::OK;
    run_one(
        &mut stepper,
        &mut inst,
        &cfg3,
        0,
        &x0,
        RolloutSlot {
            x: &mut [],
            u: &mut [],
            x_final: &mut x_final,
            status: &mut status,
            y: &mut [],
        },
        &mut x,
        &mut u,
        &mut scratch,
        &AtomicBool::new(false),
    );
    let scale = x_final.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let err = (0..4)
        .map(|i| (inst.estimate()[i] - x_final[i]).abs())
        .fold(0.0, f64::max);
    println!("at 10 s: max |xhat - x| = {err:.2e} (state scale {scale:.2e}, initial error 0.58)");
    assert!(err < 1e-3 * 0.58);
}

/// Noise std 0.01 m on `y`. A batch of 16 rollouts (8 distinct initial states, each twice)
/// run with 1 and with 2 threads gives bit-identical records; the two copies of each initial
/// state differ (noise depends on the rollout index); a rerun is identical.
#[test]
fn noise_is_reproducible_and_independent_of_thread_count() {
    let obs = LuenbergerObserver::new(spec(0.01)).unwrap();
    let mut x0 = vec![];
    for i in 0..8 {
        let s = 0.1 * (i as f64 + 1.0);
        x0.extend([s, -s, 0.0, 0.0]);
    }
    let x0: Vec<f64> = [x0.clone(), x0].concat();
    let cfg = config(DT, 2000, 10, CONTROL_EVERY);
    let one = run(&PLANT, &obs, &x0, &cfg, Some(1));
    let two = run(&PLANT, &obs, &x0, &cfg, Some(2));
    let again = run(&PLANT, &obs, &x0, &cfg, Some(2));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(one.status.iter().all(|s| s.code == StatusCode::Ok));
    assert_eq!(bits(&one.x), bits(&two.x));
    assert_eq!(bits(&one.u), bits(&two.u));
    assert_eq!(bits(&two.u), bits(&again.u));
    for i in 0..8 {
        assert_ne!(
            bits(&one.u[i * one.t..(i + 1) * one.t]),
            bits(&one.u[(i + 8) * one.t..(i + 9) * one.t])
        );
    }
    // Without noise the copies coincide, so the difference above is the noise.
    let quiet = LuenbergerObserver::new(spec(0.0)).unwrap();
    let q = run(&PLANT, &quiet, &x0, &cfg, Some(2));
    assert_eq!(bits(&q.u[..q.t]), bits(&q.u[8 * q.t..9 * q.t]));
    let _ = obs.instance();
}

/// The counter-based Gaussian: mean within 4 sigma/sqrt(n) = 0.0089 of 0 and variance within
/// 4 sqrt(2/n) = 0.0126 of 1 over n = 2e5 samples; a pure function of its counters.
#[test]
fn counter_gaussian_is_standard_normal_and_pure() {
    let n = 200_000;
    let samples: Vec<f64> = (0..n)
        .map(|i| counter_gaussian(7, (i % 97) as u64, (i / 97) as u64, (i % 3) as u64))
        .collect();
    let mean = samples.iter().sum::<f64>() / n as f64;
    let var = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
    println!("counter_gaussian: mean {mean:.4}, variance {var:.4}");
    assert!(mean.abs() < 0.0089 && (var - 1.0).abs() < 0.0126);
    assert_eq!(
        counter_gaussian(1, 2, 3, 4).to_bits(),
        counter_gaussian(1, 2, 3, 4).to_bits()
    );
    assert_ne!(counter_gaussian(1, 2, 3, 4), counter_gaussian(1, 2, 3, 5));
    assert_ne!(counter_gaussian(1, 2, 3, 4), counter_gaussian(1, 3, 3, 4));
}
