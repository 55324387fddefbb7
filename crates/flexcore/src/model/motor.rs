//! A DC motor driven by its winding voltage (without inductance the current follows the
//! voltage at once).
//!
//! With torque constant `K_t` (N m/A), back-EMF constant `K_e` (V s/rad), winding resistance
//! `R` (ohm) and gear `n`, the motor turns at `n qdot` and
//!
//! ```text
//! i     = (V - K_e n qdot) / R                       (A)
//! tau   = n K_t i = (n K_t / R) V - (n^2 K_t K_e / R) qdot   (joint torque, N m)
//! ```
//!
//! so the input matrix entry is `n K_t / R` (N m/V) and the back-EMF acts as the viscous
//! friction `n^2 K_t K_e / R` (N m s/rad; part of the dissipated power: the winding's `i^2 R`
//! less the electrical input it does not see). At a constant voltage on a joint with viscous
//! friction `b` and no other load the joint settles at
//! `qdot = n K_t V / (R b + n^2 K_t K_e)` with current `i = (V - K_e n qdot) / R`.
//! With a winding inductance `L > 0` the current is a state instead ([`Winding`]),
//!
//! ```text
//! L di/dt = V - R i - K_e n qdot,      tau = n K_t i        (B entry n K_t, N m/A)
//! ```
//!
//! stored as `1/2 L i^2` and dissipating `R i^2`. Every model with per-joint drives (the
//! two-link arm's `inductance`, and the drives of [`joint_extras`](super::joint_extras)) keeps
//! its windings in one [`Windings`] and gets its state methods from [`winding_states!`].

use crate::error::{require_non_negative, require_positive, ModelError, ParamError};
use crate::model::{Energy, Mechanism};
use crate::scalar::Real;

/// A voltage-driven DC motor (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcMotor {
    /// `K_t` (N m/A).
    pub torque_constant: f64,
    /// `K_e` (V s/rad).
    pub back_emf: f64,
    /// `R` (ohm).
    pub resistance: f64,
}

impl DcMotor {
    /// Joint torque per volt behind gear `n`, `n K_t / R` (N m/V).
    pub fn input_gain(&self, gear: f64) -> f64 {
        gear * self.torque_constant / self.resistance
    }

    /// The back-EMF's viscous friction on the joint behind gear `n`, `n^2 K_t K_e / R`
    /// (N m s/rad).
    pub fn back_emf_damping(&self, gear: f64) -> f64 {
        gear * gear * self.torque_constant * self.back_emf / self.resistance
    }

    /// The winding current at voltage `v` and joint speed `qdot` behind gear `n` (A).
    pub fn current(&self, gear: f64, v: f64, qdot: f64) -> f64 {
        (v - self.back_emf * gear * qdot) / self.resistance
    }

    /// Checks the three numbers; `joint` names the entry (`resistance[0]`).
    pub fn validate(&self, joint: usize) -> Result<(), ParamError> {
        require_positive(&format!("torque_constant[{joint}]"), self.torque_constant)?;
        require_non_negative(&format!("back_emf[{joint}]"), self.back_emf)?;
        require_positive(&format!("resistance[{joint}]"), self.resistance)
    }
}

/// A DC motor's winding with inductance: its current `i` (A) is a state (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winding {
    pub motor: DcMotor,
    /// Gear ratio `n` between the motor and the coordinate it turns.
    pub gear: f64,
    /// `L` (H), `> 0`.
    pub inductance: f64,
    /// The coordinate the motor turns (its speed drives the back-EMF).
    pub coordinate: usize,
    /// The joint the motor drives (from 0), for the state's name `i<joint + 1>`.
    pub joint: usize,
}

impl Winding {
    /// Coordinate torque per ampere, `n K_t` (N m/A).
    pub fn torque_gain(&self) -> f64 {
        self.gear * self.motor.torque_constant
    }
}

/// The windings of a model, one per input in input order (empty: no current states). The
/// current states follow the velocities, `x = [q, qdot, i]`; the model's mechanical methods
/// then take the currents as their input. Allocation-free after construction.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Windings(Vec<Winding>);

impl Windings {
    /// The windings of inputs `0, 1, ...`, in that order.
    pub fn new(windings: Vec<Winding>) -> Self {
        Self(windings)
    }

    /// Number of current states.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The winding of input `k`.
    pub fn get(&self, k: usize) -> &Winding {
        &self.0[k]
    }

    /// The inductances (H), in input order, printed (`[0.005]`) for error messages.
    pub fn inductances(&self) -> String {
        format!(
            "{:?}",
            self.0.iter().map(|w| w.inductance).collect::<Vec<_>>()
        )
    }

    /// `di (len,)`: `L di/dt = V - R i - K_e n qdot` from the velocities `qd (nq,)`, the
    /// currents `i (len,)` and the voltages `v (len,)` (A/s).
    #[inline]
    pub fn current_derivative<T: Real>(&self, qd: &[T], i: &[T], v: &[T], di: &mut [T]) {
        for (k, w) in self.0.iter().enumerate() {
            let m = &w.motor;
            let emf = T::c(m.back_emf * w.gear) * qd[w.coordinate];
            di[k] = (v[k] - T::c(m.resistance) * i[k] - emf) / T::c(w.inductance);
        }
    }

    /// Adds each winding's magnetic energy `1/2 L i^2` to the kinetic energy (J).
    #[inline]
    pub fn add_energy<T: Real>(&self, i: &[T], e: &mut Energy<T>) {
        for (w, &ik) in self.0.iter().zip(i) {
            e.kinetic += T::c(0.5 * w.inductance) * ik * ik;
        }
    }

    /// Adds each winding's `R i^2` and the conversion mismatch `(K_e - K_t) n qdot i` (zero
    /// in SI units, where `K_e = K_t`) to `p` (W), so that `dE/dt = sum V i - p`.
    #[inline]
    pub fn add_dissipated_power<T: Real>(&self, qd: &[T], i: &[T], p: &mut T) {
        for (w, &ik) in self.0.iter().zip(i) {
            let m = &w.motor;
            let speed = qd[w.coordinate];
            let mismatch = (m.back_emf - m.torque_constant) * w.gear;
            *p += T::c(m.resistance) * ik * ik + T::c(mismatch) * speed * ik;
        }
    }

    /// `xdot = f(x, u)` of `model` with these windings: `x = [q, qdot, i]`, the mechanics
    /// driven by the currents and the currents by the voltages `u`; without windings the
    /// trait's own `[q, qdot]` path, operation for operation.
    #[inline]
    pub fn state_derivative<M: Mechanism, T: Real>(
        &self,
        model: &M,
        data: &mut M::Data<T>,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> Result<(), ModelError> {
        let nq = model.nq();
        let (q, rest) = x.split_at(nq);
        let (qdot_out, rest_out) = xdot.split_at_mut(nq);
        if self.is_empty() {
            qdot_out.copy_from_slice(rest);
            return model.forward_dynamics(data, q, rest, u, rest_out);
        }
        let (qd, i) = rest.split_at(nq);
        let (qdd, di) = rest_out.split_at_mut(nq);
        qdot_out.copy_from_slice(qd);
        model.forward_dynamics(data, q, qd, i, qdd)?;
        self.current_derivative(qd, i, u, di);
        Ok(())
    }
}

/// The [`Mechanism`] methods of a model's current states, inside its `impl Mechanism`: the
/// model has `fn windings(&self) -> &Windings` (and writes its own `extra_states_parameter`).
macro_rules! winding_states {
    () => {
        fn n_extra(&self) -> usize {
            self.windings().len()
        }
        /// `i<j>`: the current of joint `j`'s motor (A), joints from 1.
        fn extra_state_name(&self, k: usize) -> String {
            format!("i{}", self.windings().get(k).joint + 1)
        }
        #[inline]
        fn state_derivative<T: Real>(
            &self,
            data: &mut Self::Data<T>,
            x: &[T],
            u: &[T],
            xdot: &mut [T],
        ) -> Result<(), ModelError> {
            self.windings().state_derivative(self, data, x, u, xdot)
        }
        fn state_energy<T: Real>(&self, data: &mut Self::Data<T>, x: &[T]) -> Energy<T> {
            let nq = self.nq();
            let mut e = self.energy(data, &x[..nq], &x[nq..2 * nq]);
            self.windings().add_energy(&x[2 * nq..], &mut e);
            e
        }
        /// The mechanical losses and each winding's (`Windings::add_dissipated_power`).
        fn state_dissipated_power<T: Real>(&self, data: &mut Self::Data<T>, x: &[T]) -> T {
            let nq = self.nq();
            let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
            let mut p = self.dissipated_power(data, q, qd);
            self.windings()
                .add_dissipated_power(qd, &x[2 * nq..], &mut p);
            p
        }
    };
}
pub(crate) use winding_states;
