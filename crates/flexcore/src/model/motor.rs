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
//! With a winding inductance `L > 0` the current is a state instead,
//! `L di/dt = V - R i - K_e n qdot` and `tau = n K_t i`: the two-link arm's `inductance`
//! (`TwoLinkArm::with_inductance`) adds it after the velocities.

use crate::error::{require_non_negative, require_positive, ParamError};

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
