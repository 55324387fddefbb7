//! Joint limits as stiff one-sided spring-dampers (hard stops).
//!
//! Beyond the upper stop `q_max` the penetration is `d = q - q_max > 0` and the stop pushes
//! back with `tau = max(0, k d + c qdot)` (added to the bias `h`, so it acts as `-tau`);
//! below the lower stop likewise with `d = q_min - q` and `tau = -max(0, k d - c qdot)`. The
//! `max` keeps the stop from pulling the joint back in (no sticking to the stop). The spring
//! stores `k d^2 / 2` (part of the potential energy) and the rest, `qdot (tau - k d)` (>= 0
//! whether or not the `max` clips), is dissipated power, so the energy balance of
//! `Mechanism::dissipated_power` holds with stops too.
//!
//! Penetration bound: with no gravity and no input, energy conservation gives `k d^2 / 2 <=
//! T_0`, so an impact with kinetic energy `T_0` penetrates at most `sqrt(2 T_0 / k)`; for one
//! joint of inertia `J` hitting at `v`, `d <= v sqrt(J / k)`. A stop of stiffness `k` makes
//! the dynamics stiff: explicit methods need `dt` well below `sqrt(J / k)` near the stop.

use crate::error::{require_non_negative, ParamError};
use crate::scalar::Real;

/// The stops of one joint (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// `q_min` (rad), `-inf` for none.
    pub lower: f64,
    /// `q_max` (rad), `+inf` for none.
    pub upper: f64,
    /// `k` (N m/rad).
    pub stiffness: f64,
    /// `c` (N m s/rad).
    pub damping: f64,
}

impl JointLimit {
    /// No stops.
    pub const NONE: Self = Self {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        stiffness: 1e4,
        damping: 0.0,
    };

    /// Whether the joint is free (`q_min = -inf`, `q_max = +inf`).
    pub fn is_none(&self) -> bool {
        self.lower == f64::NEG_INFINITY && self.upper == f64::INFINITY
    }

    /// `(penetration d >= 0, +1 above the upper stop / -1 below the lower one)`, or `None`.
    #[inline(always)]
    fn penetration<T: Real>(&self, q: T) -> Option<(T, T)> {
        if q > T::c(self.upper) {
            Some((q - T::c(self.upper), T::one()))
        } else if q < T::c(self.lower) {
            Some((T::c(self.lower) - q, -T::one()))
        } else {
            None
        }
    }

    /// The stop torque to add to `h` at `(q, qdot)` (N m).
    #[inline(always)]
    pub fn torque<T: Real>(&self, q: T, v: T) -> T {
        match self.penetration(q) {
            Some((d, side)) => {
                let push = T::c(self.stiffness) * d + T::c(self.damping) * v * side;
                if push > T::zero() {
                    push * side
                } else {
                    T::zero()
                }
            }
            None => T::zero(),
        }
    }

    /// The spring's energy `k d^2 / 2` (J).
    #[inline(always)]
    pub fn energy<T: Real>(&self, q: T) -> T {
        match self.penetration(q) {
            Some((d, _)) => T::c(0.5 * self.stiffness) * d * d,
            None => T::zero(),
        }
    }

    /// The power the stop dissipates, `qdot (tau - k d side)` (W, >= 0).
    #[inline(always)]
    pub fn dissipated_power<T: Real>(&self, q: T, v: T) -> T {
        match self.penetration(q) {
            Some((d, side)) => v * (self.torque(q, v) - T::c(self.stiffness) * d * side),
            None => T::zero(),
        }
    }

    /// Checks the numbers; `joint` names the entry (`limit_lower[1]`).
    pub fn validate(&self, joint: usize) -> Result<(), ParamError> {
        if self.lower.is_nan() || self.upper.is_nan() || self.lower >= self.upper {
            return Err(ParamError::new(
                format!("limit_lower[{joint}], limit_upper[{joint}]"),
                format!("{}, {}", self.lower, self.upper),
                "lower < upper, no NaN (-inf / inf for no stop)",
            ));
        }
        require_non_negative(&format!("limit_stiffness[{joint}]"), self.stiffness)?;
        require_non_negative(&format!("limit_damping[{joint}]"), self.damping)
    }
}
