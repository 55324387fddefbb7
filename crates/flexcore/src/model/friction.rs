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
            * saturating_tanh(v / T::c(self.smoothing))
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

/// `tanh(x)`, exactly `+-1` beyond `|x| = 20`. For `f64` that is the same value bit for bit
/// (`tanh` rounds to `+-1` from `|x| = 19.1` on), but dual numbers compute `tanh` as
/// `sinh / cosh`, which is `inf / inf = NaN` from `|x| = 710` on: a joint sliding at 0.71
/// rad/s with `eps = 1e-3` would give the Rosenbrock method a NaN Jacobian. The derivative
/// beyond the cut is 0 instead of `sech^2 x < 2e-17`.
#[inline(always)]
fn saturating_tanh<T: Real>(x: T) -> T {
    let cut = T::c(20.0);
    if x > cut {
        T::one()
    } else if x < -cut {
        -T::one()
    } else {
        x.tanh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn saturated_tanh_is_the_f64_tanh_and_has_finite_dual_derivatives() {
        for x in [
            -1e6f64, -800.0, -20.5, -20.0, -19.0, -1.0, 0.0, 0.3, 19.5, 20.0, 25.0, 1e300,
        ] {
            assert_eq!(saturating_tanh(x).to_bits(), f64::tanh(x).to_bits(), "{x}");
        }
        let f = JointFriction {
            coulomb: 0.5,
            stribeck: 0.3,
            stribeck_velocity: 0.1,
            smoothing: 1e-3,
        };
        // Sliding fast: the torque is the Coulomb level, its derivative (the Stribeck slope,
        // here exp(-2500) = 0) finite.
        let t = f.torque(Dual64::new(5.0, 1.0));
        assert_eq!(t.re, 0.5);
        assert!(t.eps.is_finite());
        // In the smoothing layer: d tau / dv = (F_c + F_s e^-r^2) sech^2(v/eps) / eps
        // - 2 v / v_s^2 F_s e^-r^2 tanh(v/eps), against the closed form to 1e-12.
        let v = 4e-4;
        let d = f.torque(Dual64::new(v, 1.0)).eps;
        let (e, th) = ((-(v / 0.1f64).powi(2)).exp(), (v / 1e-3f64).tanh());
        let exact = (0.5 + 0.3 * e) * (1.0 - th * th) / 1e-3 - 2.0 * v / 0.01 * 0.3 * e * th;
        assert!((d - exact).abs() <= 1e-12 * exact.abs(), "{d} {exact}");
    }
}
