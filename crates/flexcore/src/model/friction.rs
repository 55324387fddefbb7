//! Joint friction beyond viscous: Coulomb and Stribeck, smoothly regularised.
//!
//! At a joint turning at `v` (rad/s):
//!
//! ```text
//! tau_f(v) = (F_c + F_s exp(-(v / v_s)^2)) tanh(v / eps)
//! ```
//!
//! `F_c` the Coulomb level (N m), `F_s` the extra static (Stribeck) friction, so the breakaway
//! torque is `F_c + F_s`; `v_s` the Stribeck velocity (rad/s) and `eps` the regularisation
//! velocity scale (rad/s). `v tau_f(v) >= 0` (it only dissipates) and is part of
//! `Mechanism::dissipated_power`. The `tanh` replaces the sign function: under a constant load
//! `tau < F_c + F_s` a joint at rest creeps at `v ~ eps atanh(tau / (F_c + F_s))` (for `v <<
//! v_s`) instead of sticking exactly; that is the stated tolerance of "stays at rest". The
//! slope at rest, `(F_c + F_s) / eps`, makes the dynamics stiff for small `eps`: explicit
//! methods need `dt` below about `2.8 J eps / (F_c + F_s)` (`J` the joint's inertia), the
//! Rosenbrock method does not.

use crate::error::{require_non_negative, require_positive, ParamError};
use crate::scalar::Real;

/// Coulomb and Stribeck friction of one joint (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFriction {
    /// `F_c` (N m).
    pub coulomb: f64,
    /// `F_s` (N m), static friction above `F_c`.
    pub stribeck: f64,
    /// `v_s` (rad/s).
    pub stribeck_velocity: f64,
    /// `eps` (rad/s).
    pub smoothing: f64,
}

impl JointFriction {
    /// No Coulomb or Stribeck friction (the joint keeps only its viscous term).
    pub const NONE: Self = Self {
        coulomb: 0.0,
        stribeck: 0.0,
        stribeck_velocity: 0.1,
        smoothing: 1e-3,
    };

    /// Whether this adds nothing (`F_c = F_s = 0`).
    pub fn is_none(&self) -> bool {
        self.coulomb == 0.0 && self.stribeck == 0.0
    }

    /// The breakaway torque `F_c + F_s` (N m).
    pub fn breakaway(&self) -> f64 {
        self.coulomb + self.stribeck
    }

    /// `tau_f(v)` (N m), opposing the motion when added to the bias `h`.
    #[inline(always)]
    pub fn torque<T: Real>(&self, v: T) -> T {
        let r = v / T::c(self.stribeck_velocity);
        (T::c(self.coulomb) + T::c(self.stribeck) * (-(r * r)).exp())
            * (v / T::c(self.smoothing)).tanh()
    }

    /// Checks the four numbers; `joint` names the entry (`coulomb[1]`).
    pub fn validate(&self, joint: usize) -> Result<(), ParamError> {
        require_non_negative(&format!("coulomb[{joint}]"), self.coulomb)?;
        require_non_negative(&format!("stribeck[{joint}]"), self.stribeck)?;
        require_positive(
            &format!("stribeck_velocity[{joint}]"),
            self.stribeck_velocity,
        )?;
        require_positive("friction_smoothing", self.smoothing)
    }
}
