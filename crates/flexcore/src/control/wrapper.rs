//! Controllers around one inner controller (saturation, a sensor and actuator, disturbances):
//! [`Wrapper`] and [`InstanceWrapper`] say once that the sizes, the batch checks, the reset and
//! the faults are the inner controller's, so each wrapper writes only what it adds.

use super::{ControlFault, Controller, ControllerInstance};
use crate::error::ParamError;

/// A controller around one inner controller: its state and input sizes and its batch checks
/// are the inner one's, and its instance wraps the inner one's instance.
pub trait Wrapper: Send + Sync {
    /// The wrapped controller.
    fn inner(&self) -> &dyn Controller;
    /// This controller's instance around `inner`, an instance of [`Wrapper::inner`].
    fn wrap<'a>(
        &'a self,
        inner: Box<dyn ControllerInstance + 'a>,
    ) -> Box<dyn ControllerInstance + 'a>;
    /// Whether the wrapper adds a generalized force ([`Controller::has_generalized_force`]).
    fn adds_generalized_force(&self) -> bool {
        false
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
        self.wrap(self.inner().instance())
    }
    fn check_batch(&self, n_rollouts: usize, n_control_steps: usize) -> Result<(), ParamError> {
        self.inner().check_batch(n_rollouts, n_control_steps)
    }
    fn has_generalized_force(&self) -> bool {
        self.adds_generalized_force()
    }
}

/// The instance of a [`Wrapper`]: a reset restarts its own state then the inner instance, and
/// its faults are the inner instance's.
pub trait InstanceWrapper: Send {
    /// The wrapped instance.
    fn inner(&self) -> &dyn ControllerInstance;
    /// The wrapped instance, to reset.
    fn inner_mut(&mut self) -> &mut dyn ControllerInstance;
    /// Restarts this instance's own state for rollout `rollout` from `x0` (before the inner
    /// instance is reset).
    fn restart(&mut self, _rollout: usize, _x0: &[f64]) {}
    /// See [`ControllerInstance::control`].
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]);
    /// See [`ControllerInstance::generalized_force`].
    fn generalized_force(&self) -> Option<&[f64]> {
        None
    }
}

impl<I: InstanceWrapper> ControllerInstance for I {
    fn reset(&mut self, rollout: usize, x0: &[f64]) {
        self.restart(rollout, x0);
        self.inner_mut().reset(rollout, x0);
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        InstanceWrapper::control(self, k, t, x, u);
    }
    fn fault(&self) -> Option<ControlFault> {
        self.inner().fault()
    }
    fn generalized_force(&self) -> Option<&[f64]> {
        InstanceWrapper::generalized_force(self)
    }
}
