//! Controllers around one inner controller (saturation, a sensor and actuator, disturbances):
//! [`Wrapper`] says once that the sizes, the batch checks, the reset and the faults are the
//! inner controller's, so each wrapper writes only what it adds: its per-rollout state
//! ([`WrapperState`]) and what it does around the inner `control`.

use super::{ControlFault, Controller, ControllerInstance, LaneForm};
use crate::error::ParamError;

/// A controller around one inner controller: its state and input sizes and its batch checks
/// are the inner one's, and its instance is the inner one's inside a [`Wrapped`].
pub trait Wrapper: Send + Sync {
    /// The wrapper's own per-rollout state (buffers allocated by [`Wrapper::state`]).
    type State<'a>: WrapperState + 'a
    where
        Self: 'a;
    /// The wrapped controller.
    fn inner(&self) -> &dyn Controller;
    /// A fresh state for one instance.
    fn state(&self) -> Self::State<'_>;
    /// Whether the wrapper adds a generalized force ([`Controller::has_generalized_force`]).
    fn adds_generalized_force(&self) -> bool {
        false
    }
    /// The wrapper with its inner controller as one lane law, if it is one
    /// ([`Controller::lane_form`]); `None` (the scalar engine) unless the wrapper says how.
    fn lane_form(&self) -> Option<LaneForm> {
        None
    }
}

impl<W: Wrapper> Controller for W {
    fn nx(&self) -> usize {
        self.inner().nx()
    }
    fn nu(&self) -> usize {
        self.inner().nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(Wrapped {
            inner: self.inner().instance(),
            state: self.state(),
        })
    }
    fn check_batch(&self, n_rollouts: usize, n_control_steps: usize) -> Result<(), ParamError> {
        self.inner().check_batch(n_rollouts, n_control_steps)
    }
    fn has_generalized_force(&self) -> bool {
        self.adds_generalized_force()
    }
    fn lane_form(&self) -> Option<LaneForm> {
        Wrapper::lane_form(self)
    }
}

/// The inner instance a [`WrapperState`] calls.
pub type Inner<'a> = dyn ControllerInstance + 'a;

/// What a [`Wrapper`] keeps per rollout and does around the inner instance.
pub trait WrapperState: Send {
    /// Restarts the wrapper's own state for rollout `rollout` from `x0` (the inner instance is
    /// reset after it).
    fn restart(&mut self, _rollout: usize, _x0: &[f64]) {}
    /// [`ControllerInstance::control`], with the inner instance to call.
    fn control(&mut self, inner: &mut Inner, k: usize, t: f64, x: &[f64], u: &mut [f64]);
    /// See [`ControllerInstance::generalized_force`].
    fn generalized_force(&self) -> Option<&[f64]> {
        None
    }
}

/// The instance of a [`Wrapper`]: its state around the inner instance, whose faults it reports.
pub struct Wrapped<'a, S> {
    inner: Box<dyn ControllerInstance + 'a>,
    state: S,
}

impl<S: WrapperState> ControllerInstance for Wrapped<'_, S> {
    fn reset(&mut self, rollout: usize, x0: &[f64]) {
        self.state.restart(rollout, x0);
        self.inner.reset(rollout, x0);
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        self.state.control(&mut *self.inner, k, t, x, u);
    }
    fn fault(&self) -> Option<ControlFault> {
        self.inner.fault()
    }
    fn generalized_force(&self) -> Option<&[f64]> {
        self.state.generalized_force()
    }
}
