//! The model-based controllers on a flexible model (`nq > n_joints`): a one-mode flexible link
//! written here (the library's flexible models are on another branch; the controllers only use
//! the `Mechanism` trait, so they run on those unchanged).

use crate::support::{config, run};
use flexcore::control::{CollocatedPfl, ComputedTorque, Controller, JointPd, Reference};
use flexcore::model::{Energy, Mechanism, OutputKind};
use flexcore::rollout::StatusCode;
use flexcore::{ModelError, Real};
use nalgebra::DMatrix;

/// Hub angle `theta` (rad, from the downward vertical) and one modal coordinate `delta` (m):
/// `T = (J + mu delta^2) theta'^2 / 2 + c theta' delta' + m delta'^2 / 2`,
/// `V = k delta^2 / 2 - mgl cos theta`, modal damping `d`. Hub torque `u` on `theta`.
/// `M = [[J + mu delta^2, c], [c, m]]`,
/// `h = [2 mu delta delta' theta' + mgl sin theta, -mu delta theta'^2 + k delta + d delta']`.
struct OneMode {
    j: f64,
    mu: f64,
    c: f64,
    m: f64,
    k: f64,
    d: f64,
    mgl: f64,
}

const LINK: OneMode = OneMode {
    j: 0.5,
    mu: 0.3,
    c: 0.2,
    m: 0.15,
    k: 60.0, // first mode near sqrt(k / (m - c^2/J)) = 24 rad/s
    d: 0.02,
    mgl: 2.0,
};

impl Mechanism for OneMode {
    type Data<T: Real> = ();
    fn nq(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn n_joints(&self) -> usize {
        1
    }
    fn make_data<T: Real>(&self) {}
    fn mass_matrix<T: Real>(&self, _: &mut (), q: &[T], out: &mut DMatrix<T>) {
        out[(0, 0)] = T::c(self.j) + T::c(self.mu) * q[1] * q[1];
        out[(0, 1)] = T::c(self.c);
        out[(1, 0)] = T::c(self.c);
        out[(1, 1)] = T::c(self.m);
    }
    fn bias<T: Real>(&self, _: &mut (), q: &[T], qd: &[T], out: &mut [T]) {
        let mu = T::c(self.mu);
        out[0] = (mu + mu) * q[1] * qd[1] * qd[0] + T::c(self.mgl) * q[0].sin();
        out[1] = -mu * q[1] * qd[0] * qd[0] + T::c(self.k) * q[1] + T::c(self.d) * qd[1];
    }
    fn input_matrix<T: Real>(&self, _: &mut (), _q: &[T], out: &mut DMatrix<T>) {
        out[(0, 0)] = T::one();
        out[(1, 0)] = T::zero();
    }
    fn forward_dynamics<T: Real>(
        &self,
        d: &mut (),
        q: &[T],
        qd: &[T],
        u: &[T],
        qdd: &mut [T],
    ) -> Result<(), ModelError> {
        let mut m = DMatrix::zeros(2, 2);
        self.mass_matrix(d, q, &mut m);
        let mut h = [T::zero(); 2];
        self.bias(d, q, qd, &mut h);
        let (r1, r2) = (u[0] - h[0], -h[1]);
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        qdd[0] = (m[(1, 1)] * r1 - m[(0, 1)] * r2) / det;
        qdd[1] = (m[(0, 0)] * r2 - m[(1, 0)] * r1) / det;
        Ok(())
    }
    fn energy<T: Real>(&self, _: &mut (), q: &[T], qd: &[T]) -> Energy<T> {
        let half = T::c(0.5);
        let m11 = T::c(self.j) + T::c(self.mu) * q[1] * q[1];
        Energy {
            kinetic: half * m11 * qd[0] * qd[0]
                + T::c(self.c) * qd[0] * qd[1]
                + half * T::c(self.m) * qd[1] * qd[1],
            potential: half * T::c(self.k) * q[1] * q[1] - T::c(self.mgl) * q[0].cos(),
        }
    }
    fn dissipated_power<T: Real>(&self, _: &mut (), _q: &[T], qd: &[T]) -> T {
        T::c(self.d) * qd[1] * qd[1]
    }
    fn output_len(&self, kind: OutputKind) -> Option<usize> {
        matches!(kind, OutputKind::Joint).then_some(1)
    }
    fn output<T: Real>(&self, _: &mut (), _kind: OutputKind, q: &[T], out: &mut [T]) {
        out[0] = q[0];
    }
}

fn quintic() -> Reference {
    Reference::quintic(vec![0.0], vec![1.0], 0.0, 0.5).unwrap()
}

/// The seed's computed torque is the rigid design: at any state it outputs
/// `J (qdd_r + Kd (qd_r - qd) + Kp (q_r - q)) + mgl sin theta`, blind to `delta` (tolerance
/// 1e-12: the same arithmetic). Run on the flexible link it excites the mode (control
/// spillover: `|delta|` reaches > 1e-3 m) and the hub error no longer follows
/// `e'' + Kd e' + Kp e = 0` (departure > 1e-3 rad), while collocated PFL, which accounts for
/// the mode, imposes the hub acceleration exactly (1e-9 rad/s^2, see `control_pfl.rs`).
#[test]
fn computed_torque_is_the_rigid_design_and_spills_over() {
    let (kp, kd) = (400.0, 40.0);
    let ct = ComputedTorque::new(LINK, quintic(), vec![kp], vec![kd]).unwrap();
    let mut inst = ct.instance();
    let x = [0.3, 0.02, -0.5, 1.5];
    inst.reset(0, &x);
    let mut u = [0.0];
    let t = 0.2;
    inst.control(0, t, &x, &mut u);
    let (mut qr, mut qdr, mut qddr) = ([0.0], [0.0], [0.0]);
    quintic().eval(t, &mut qr, &mut qdr, &mut qddr);
    let rigid =
        LINK.j * (qddr[0] + kd * (qdr[0] - x[2]) + kp * (qr[0] - x[0])) + LINK.mgl * x[0].sin();
    assert!((u[0] - rigid).abs() < 1e-12, "{} vs {rigid}", u[0]);

    let dt = 1e-4;
    let b = run(&LINK, &ct, &[0.0; 4], &config(dt, 10_000, 10, 1), Some(1));
    assert_eq!(b.status[0].code, StatusCode::Ok);
    let (mut delta_max, mut dev_max): (f64, f64) = (0.0, 0.0);
    for j in 0..b.t {
        let x = b.x_at(0, j);
        quintic().eval((j * 10) as f64 * dt, &mut qr, &mut qdr, &mut qddr);
        // From zero initial error the ideal error stays zero.
        dev_max = dev_max.max((qr[0] - x[0]).abs());
        delta_max = delta_max.max(x[1].abs());
    }
    println!("rigid computed torque on the flexible link: max |delta| = {delta_max:.2e} m, max |e| = {dev_max:.2e} rad");
    assert!(delta_max > 1e-3 && dev_max > 1e-3);

    let pfl = CollocatedPfl::new(LINK, quintic(), vec![kp], vec![kd]).unwrap();
    let b = run(&LINK, &pfl, &[0.0; 4], &config(1e-3, 1000, 1, 1), Some(1));
    let mut worst: f64 = 0.0;
    let mut qdd = [0.0; 2];
    // The final record carries the input held over the last interval, not one computed there.
    for j in 0..b.t - 1 {
        let x = b.x_at(0, j);
        LINK.forward_dynamics(&mut (), &x[..2], &x[2..], b.u_at(0, j), &mut qdd)
            .unwrap();
        worst = worst.max((qdd[0] - pfl.commanded_acceleration(j as f64 * 1e-3, x)[0]).abs());
    }
    println!("collocated PFL on the flexible link: max |theta'' - v| = {worst:.2e}");
    assert!(worst < 1e-9);
}

/// PD with gravity compensation on the flexible link: the compensation is `h(q, 0)` on the
/// hub row, `mgl sin theta` (the modal stiffness is not on the hub row): 1e-12.
#[test]
fn pd_gravity_compensation_uses_h_at_zero_velocity() {
    let pd = JointPd::new(
        LINK,
        Reference::setpoint(vec![0.4]).unwrap(),
        vec![5.0],
        vec![1.0],
        true,
    )
    .unwrap();
    let mut inst = pd.instance();
    let x = [0.1, 0.03, 0.2, -1.0];
    inst.reset(0, &x);
    let mut u = [0.0];
    inst.control(0, 0.0, &x, &mut u);
    let want = 5.0 * (0.4 - 0.1) + 1.0 * (0.0 - 0.2) + LINK.mgl * 0.1_f64.sin();
    assert!((u[0] - want).abs() < 1e-12);
}
