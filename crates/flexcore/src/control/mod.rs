//! Controllers: the [`Controller`] trait and the basic laws.
//!
//! A controller is split like a model: the [`Controller`] is immutable and shared by all
//! rollouts and threads (gains, references, model copies); a [`ControllerInstance`] holds the
//! per-rollout state (observer states, switching flags, the rollout's row of an open-loop
//! array) and is made once per worker, then [`reset`](ControllerInstance::reset) at the start of
//! each rollout. `control` is called once per control period (zero-order hold) and must not
//! allocate.
//!
//! The library (one module per family; model-based controllers are generic over any
//! [`Mechanism`](crate::Mechanism) with joint-torque inputs and hold their own model workspace
//! per instance, so they run unchanged on rigid and flexible models):
//!
//! * [`reference`](mod@reference): setpoint, step, quintic, sinusoid, piecewise-linear, shaped references.
//! * [`pd`]: collocated joint PD with optional gravity compensation `h(q, 0)`.
//! * [`computed_torque`]: the seed's computed torque on the rigid model (`delta = 0`).
//! * [`pfl`]: collocated and non-collocated partial feedback linearization (Spong 1994).
//! * [`swing_up`]: energy swing-up of the Acrobot (Tedrake's form of Spong's law).
//! * [`backstepping`]: the seed's Acrobot sketch, implemented faithfully, and full
//!   backstepping for the flexible-joint arm.
//! * [`shaping`]: ZV / ZVD input shapers and their sensitivity curves.
//! * [`observer`]: Luenberger observer output feedback with reproducible measurement noise.
//! * [`combinators`]: saturation of any controller, latched switching between two.
//! * [`StateFeedback`], [`OpenLoop`], [`ZeroInput`]: the basic laws.
//!
//! Faults: an instance that meets a condition it cannot handle (singular coupling, a mass
//! matrix that lost definiteness) records a [`ControlFault`], readable with
//! [`ControllerInstance::fault`]; where the rollout must stop it also outputs NaN, which the
//! batch engine reports as `non_finite`.

pub mod backstepping;
mod basic;
pub mod combinators;
pub mod computed_torque;
mod linalg;
pub mod observer;
pub mod pd;
pub mod pfl;
pub mod reference;
pub mod shaping;
pub mod swing_up;

pub use backstepping::{FlexibleJointBackstepping, FlexibleJointParams, SeedBackstepping};
pub use basic::{OpenLoop, StateFeedback, ZeroInput};
pub use combinators::{Saturated, SwitchCondition, Switching};
pub use computed_torque::ComputedTorque;
pub use observer::{counter_gaussian, LuenbergerObserver, ObserverSpec};
pub use pd::JointPd;
pub use pfl::{CollocatedPfl, NonCollocatedPfl, SingularPolicy};
pub use reference::Reference;
pub use shaping::Shaper;
pub use swing_up::EnergySwingUp;

use crate::error::{ModelError, ParamError};

/// A condition a controller instance met during a rollout and could not handle, e.g. a
/// singular inertial coupling in non-collocated partial feedback linearization. The instance
/// keeps the first one of the rollout (cleared by `reset`) and returns it from
/// [`ControllerInstance::fault`]. The batch engine does not read faults; a controller that must
/// stop a batch rollout outputs NaN instead, which the engine flags as `non_finite` (see
/// [`SingularPolicy`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlFault {
    /// Control step at which it happened.
    pub k: usize,
    /// Time (s).
    pub t: f64,
    pub error: ModelError,
}

/// A control law, shared by all rollouts.
pub trait Controller: Send + Sync {
    /// State size it expects.
    fn nx(&self) -> usize;
    /// Input size it produces.
    fn nu(&self) -> usize;
    /// Makes a per-worker instance (allocation allowed here, not in `control`).
    fn instance(&self) -> Box<dyn ControllerInstance + '_>;
    /// Checks that the controller can serve a batch of `n_rollouts` rollouts of
    /// `n_control_steps` control periods (e.g. an open-loop array's shape).
    fn check_batch(&self, _n_rollouts: usize, _n_control_steps: usize) -> Result<(), ParamError> {
        Ok(())
    }
    /// The plain state feedback behind this controller, if it is one: the batch engine can
    /// then evaluate it in SIMD lanes (`rollout::lanes`).
    fn as_state_feedback(&self) -> Option<&StateFeedback> {
        None
    }
}

/// The per-rollout state of a controller.
pub trait ControllerInstance: Send {
    /// Starts rollout `rollout` (its index in the batch) from `x0`.
    fn reset(&mut self, rollout: usize, x0: &[f64]);
    /// Computes `u` at control step `k` (time `t`, s) from the state `x` (`(nx,)` -> `(nu,)`).
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]);
    /// The first fault of the current rollout, if any (see [`ControlFault`]).
    fn fault(&self) -> Option<ControlFault> {
        None
    }
}

/// Clamps each `u[i]` into `[lower[i], upper[i]]` (N m).
#[inline]
pub fn saturate(u: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, &lo), &hi) in u.iter_mut().zip(lower).zip(upper) {
        *v = v.clamp(lo, hi);
    }
}

pub use crate::scalar::wrap_angle;
