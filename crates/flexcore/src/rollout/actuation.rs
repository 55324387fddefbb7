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
