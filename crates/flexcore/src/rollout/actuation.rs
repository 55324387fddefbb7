//! The engine's side of a model's [`Actuation`](crate::model::actuation::Actuation): the
//! delay line and the saturation between the controller's command and the held input.
//!
//! One [`Actuator`] per rollout lane (made once with its buffers, reset at every rollout
//! start); [`Actuator::apply`] runs once per control period, turns the command in `u` into
//! the applied input in place, and allocates nothing. Without an actuation (every model by
//! default) it does nothing, so results are bit for bit those of an engine without it.

use crate::model::Mechanism;

/// The delay line of one rollout (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct Actuator {
    /// `delay` commands of `nu` values, oldest at `head`.
    ring: Vec<f64>,
    head: usize,
    delay: usize,
    nu: usize,
}

impl Actuator {
    /// The delay line for `model`'s actuation (empty without one).
    pub fn new<M: Mechanism>(model: &M) -> Self {
        let mut a = Self {
            ring: Vec::new(),
            head: 0,
            delay: 0,
            nu: model.nu(),
        };
        a.rebind(model);
        a
    }

    /// Sizes the line for `model` (another model of a batch may have another delay; this
    /// allocates only then, between rollouts) and resets it.
    pub fn rebind<M: Mechanism>(&mut self, model: &M) {
        self.delay = model.actuation().map_or(0, |a| a.delay);
        self.nu = model.nu();
        self.ring.resize(self.delay * self.nu, 0.0);
        self.reset();
    }

    /// A fresh rollout: nothing commanded yet, so zero input for the first `delay` periods.
    pub fn reset(&mut self) {
        self.ring.fill(0.0);
        self.head = 0;
    }

    /// Replaces the command `u` by the applied input: the command of `delay` periods ago,
    /// clamped to the model's bounds. Call once per control period.
    #[inline]
    pub fn apply<M: Mechanism>(&mut self, model: &M, u: &mut [f64]) {
        let Some(actuation) = model.actuation() else {
            return;
        };
        if self.delay > 0 {
            let slot = &mut self.ring[self.head * self.nu..(self.head + 1) * self.nu];
            slot.swap_with_slice(u);
            self.head = (self.head + 1) % self.delay;
        }
        actuation.saturate(u);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::two_link::{TwoLinkArm, TwoLinkParams};

    fn arm(lower: f64, upper: f64, delay: usize) -> TwoLinkArm {
        let mut p = TwoLinkParams::spong1995();
        p.actuated = [true, true];
        TwoLinkArm::new(p)
            .unwrap()
            .with_actuation([lower, lower], [upper, upper], delay)
            .unwrap()
    }

    #[test]
    fn delay_line_returns_the_command_of_d_periods_ago_then_clamps() {
        let model = arm(-2.5, 2.5, 3);
        let mut a = Actuator::new(&model);
        let mut applied = Vec::new();
        for k in 0..8 {
            let mut u = [k as f64, -(k as f64)];
            a.apply(&model, &mut u);
            applied.push(u);
        }
        // Zero for the first 3 periods, then k - 3, clamped to [-2.5, 2.5].
        let want: Vec<[f64; 2]> = (0..8)
            .map(|k: i32| {
                let c = if k < 3 {
                    0.0
                } else {
                    f64::from(k - 3).min(2.5)
                };
                [c, -c]
            })
            .collect();
        assert_eq!(applied, want);
        a.reset();
        let mut u = [9.0, 9.0];
        a.apply(&model, &mut u);
        assert_eq!(u, [0.0, 0.0]);
    }

    #[test]
    fn no_actuation_leaves_the_command_and_the_simd_path() {
        let model = arm(f64::NEG_INFINITY, f64::INFINITY, 0);
        assert!(crate::model::Mechanism::actuation(&model).is_none());
        assert!(crate::model::Mechanism::as_two_link(&model).is_some());
        let mut a = Actuator::new(&model);
        let mut u = [1e300, -3.0];
        a.apply(&model, &mut u);
        assert_eq!(u, [1e300, -3.0]);
        let limited = arm(-1.0, 1.0, 0);
        assert!(crate::model::Mechanism::as_two_link(&limited).is_none());
    }
}
