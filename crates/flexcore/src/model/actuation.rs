//! What an arm's actuators do to the commanded input before it reaches the dynamics: a
//! saturation per input and a pure delay of whole control periods.
//!
//! Both are properties of the real actuator (a drive's current or voltage limit, a bus or
//! amplifier latency), so they are model parameters, off by default; the engine applies them
//! (`rollout::actuation::Actuator`) at the start of every control period, in every stepping
//! mode (batch, lockstep with a Python controller, the persistent `Simulator`), and records
//! the applied input, not the commanded one:
//!
//! ```text
//! u_applied(k) = clamp(u_commanded(k - d), u_min, u_max)      (k the control period)
//! u_commanded(k - d) = 0 for k < d                              (the initial buffer)
//! ```
//!
//! The bounds are in the input's units (N m of motor torque, or V with a voltage input), per
//! input; `-inf` / `inf` for none. The delay `d` counts control periods (`control_every`
//! sample intervals each), so the applied input changes only at control instants: a delay of
//! `d` periods shifts the input record by exactly `d * control_every` sample intervals. The
//! buffer starts at zero input (the actuator has received nothing yet) at every rollout start
//! or reset.

use crate::error::ParamError;

/// Saturation and delay of a model's inputs (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Actuation {
    /// Lower bound per input (input units, `-inf` for none).
    pub lower: Vec<f64>,
    /// Upper bound per input (input units, `inf` for none).
    pub upper: Vec<f64>,
    /// Pure delay in whole control periods.
    pub delay: usize,
}

impl Actuation {
    /// No saturation, no delay, for `nu` inputs.
    pub fn none(nu: usize) -> Self {
        Self {
            lower: vec![f64::NEG_INFINITY; nu],
            upper: vec![f64::INFINITY; nu],
            delay: 0,
        }
    }

    /// Whether this changes nothing.
    pub fn is_none(&self) -> bool {
        self.delay == 0 && !self.limits_anything()
    }

    /// Whether any input has a finite bound.
    pub fn limits_anything(&self) -> bool {
        self.lower.iter().any(|&v| v != f64::NEG_INFINITY)
            || self.upper.iter().any(|&v| v != f64::INFINITY)
    }

    /// Clamps `u` to the bounds in place.
    #[inline]
    pub fn saturate(&self, u: &mut [f64]) {
        for (k, v) in u.iter_mut().enumerate() {
            *v = v.clamp(self.lower[k], self.upper[k]);
        }
    }

    /// Checks the bounds; `names[k]` is how input `k`'s entry is named (`input_min[1]`).
    pub fn validate(&self, names: &[(String, String)]) -> Result<(), ParamError> {
        for (k, (lo, hi)) in self.lower.iter().zip(&self.upper).enumerate() {
            if lo.is_nan()
                || hi.is_nan()
                || lo > hi
                || *lo == f64::INFINITY
                || *hi == f64::NEG_INFINITY
            {
                return Err(ParamError::new(
                    format!("{}, {}", names[k].0, names[k].1),
                    format!("{lo}, {hi}"),
                    "lower <= upper, no NaN (-inf / inf for no limit)",
                ));
            }
        }
        Ok(())
    }
}
