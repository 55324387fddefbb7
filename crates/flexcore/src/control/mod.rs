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
//! * [`tracking`]: feedforward plus feedback along a precomputed (stable-inversion) trajectory.
//! * [`integral`]: LQI with anti-windup; [`pid`]: per-input PID with a derivative filter; [`disturbance`]: input and measurement disturbances.
//! * [`io_linearization`]: `y'' = v` on an output `y = C q`.
//! * [`StateFeedback`], [`OpenLoop`], [`ZeroInput`]: the basic laws.
//! * [`registry`]: every kind's description (name, doc, parameters) and the generic
//!   `build` / `build_free`; a new kind is one `KindSpec` and one `build` function next to its
//!   law, and one line in the `registry!` below.
//!
//! Faults: an instance that meets a condition it cannot handle (singular coupling, a mass
//! matrix that lost definiteness) records a [`ControlFault`], readable with
//! [`ControllerInstance::fault`]; where the rollout must stop it also outputs NaN, which the
//! batch engine reports as `non_finite`.

pub mod backstepping;
mod basic;
pub mod combinators;
pub mod computed_torque;
pub mod disturbance;
pub mod fuzzy;
pub mod integral;
pub mod io_linearization;
mod lane_form;
mod linalg;
pub mod mlp;
pub mod observer;
pub mod pd;
pub mod pfl;
pub mod pid;
pub mod population;
pub mod reference;
pub mod registry;
pub mod sensor_actuator;
pub mod shaping;
pub mod swing_up;
pub mod tracking;
pub mod wrapper;

pub use backstepping::{FlexibleJointBackstepping, FlexibleJointParams, SeedBackstepping};
pub use basic::{OpenLoop, StateFeedback, ZeroInput};
pub use combinators::{Saturated, SwitchCondition, Switching};
pub use computed_torque::ComputedTorque;
pub use disturbance::{Channel, Disturbance, Disturbed, Signal};
pub use fuzzy::Fuzzy;
pub use integral::{AntiWindup, Lqi};
pub use io_linearization::OutputLinearization;
pub use lane_form::{ClampedMlp, LaneForm};
pub use mlp::Mlp;
pub use observer::{counter_gaussian, LuenbergerObserver, ObserverSpec};
pub use pd::JointPd;
pub use pfl::{CollocatedPfl, NonCollocatedPfl, SingularPolicy};
pub use pid::Pid;
pub use reference::Reference;
pub use sensor_actuator::SensorActuator;
pub use shaping::Shaper;
pub use swing_up::EnergySwingUp;
pub use tracking::TrajectoryTracking;
pub use wrapper::{Wrapped, Wrapper, WrapperState};

use crate::error::{ModelError, ParamError};
use crate::model::Mechanism;
use registry::{Built, KindSpec, Params};

/// The registry: one line per native controller kind, its description and its `build`.
/// Model-free kinds are built from their parameters alone, model-based ones for a model.
macro_rules! registry {
    (
        free: [$($fs:path => $fb:path),* $(,)?],
        model: [$($ms:path => $mb:path),* $(,)?],
        plant: [$($ps:path => $pc:path),* $(,)?] $(,)?
    ) => {
        /// Every native controller kind, in registry order.
        pub const KINDS: &[&KindSpec] = &[$(&$fs,)* $(&$ms,)*];

        /// Builds a model-free kind from validated parameters.
        pub fn build_free(p: &Params) -> Result<Built, ParamError> {
            $(if p.kind.name == $fs.name {
                return $fb(p);
            })*
            Err(ParamError::new("kind", p.kind.name, "a model-free controller kind"))
        }

        /// Builds a model-based kind for `model` from validated parameters.
        pub fn build<M: Mechanism + Clone + 'static>(model: &M, p: &Params) -> Result<Built, ParamError> {
            $(if p.kind.name == $ms.name {
                return $mb(model, p);
            })*
            Err(ParamError::new("kind", p.kind.name, "a model-based controller kind"))
        }

        /// Checks the model family of a kind designed for one (sizes alone do not tell).
        fn check_plant<M: Mechanism + 'static>(model: &M, p: &Params) -> Result<(), ParamError> {
            $(if p.kind.name == $ps.name {
                return $pc(model);
            })*
            Ok(())
        }
    };
}

registry! {
    free: [
        basic::ZERO_INPUT => basic::build_zero_input,
        basic::OPEN_LOOP => basic::build_open_loop,
        basic::STATE_FEEDBACK => basic::build_state_feedback,
        combinators::SATURATED => combinators::build_saturated,
        combinators::SWITCHING => combinators::build_switching,
        backstepping::FLEXIBLE_JOINT_BACKSTEPPING => backstepping::build_flexible_joint_backstepping,
        observer::LUENBERGER_OBSERVER => observer::build_luenberger_observer,
        mlp::MLP => mlp::build_mlp,
        fuzzy::FUZZY => fuzzy::build_fuzzy,
        population::POPULATION => population::build_population,
        tracking::TRAJECTORY_TRACKING => tracking::build_trajectory_tracking,
        integral::LQI => integral::build_lqi,
        disturbance::DISTURBED => disturbance::build_disturbed,
        sensor_actuator::SENSOR_ACTUATOR => sensor_actuator::build_sensor_actuator,
        pid::PID => pid::build_pid,
    ],
    model: [
        pd::JOINT_PD => pd::build_joint_pd,
        pd::JOINT_PD_STRAIN_FEEDBACK => pd::build_joint_pd_strain_feedback,
        computed_torque::COMPUTED_TORQUE => computed_torque::build_computed_torque,
        pfl::COLLOCATED_PFL => pfl::build_collocated_pfl,
        pfl::NON_COLLOCATED_PFL => pfl::build_non_collocated_pfl,
        swing_up::ENERGY_SWING_UP => swing_up::build_energy_swing_up,
        backstepping::SEED_BACKSTEPPING => backstepping::build_seed_backstepping,
        io_linearization::OUTPUT_LINEARIZATION => io_linearization::build_output_linearization,
    ],
    plant: [
        backstepping::FLEXIBLE_JOINT_BACKSTEPPING => backstepping::check_flexible_joint_model,
    ],
}

/// Builds any kind for the model it will run on: the parameters' declared sizes
/// ([`registry::Dim`]) and, for a kind designed for one family, the model's family are
/// checked against `model` first, so a gain of the wrong shape is refused naming the kind,
/// the parameter and both shapes.
pub fn build_for<M: Mechanism + Clone + 'static>(
    model: &M,
    p: &Params,
) -> Result<Built, ParamError> {
    p.check_sizes(registry::Sizes {
        nx: model.nx(),
        nq: model.nq(),
        nu: model.nu(),
    })?;
    check_plant(model, p)?;
    if p.kind.needs_model {
        build(model, p)
    } else {
        build_free(p)
    }
}

/// The description of the kind called `name`.
pub fn kind(name: &str) -> Result<&'static KindSpec, ParamError> {
    KINDS
        .iter()
        .copied()
        .find(|k| k.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = KINDS.iter().map(|k| k.name).collect();
            ParamError::new(
                "kind",
                format!("{name:?}"),
                format!("one of {}", names.join(", ")),
            )
        })
}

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
    /// This controller's law in a form the batch engine evaluates in SIMD lanes, with the
    /// same outputs bit for bit, if it has one (see [`LaneForm`]).
    fn lane_form(&self) -> Option<LaneForm> {
        self.as_state_feedback().cloned().map(LaneForm::Feedback)
    }
    /// The population behind this controller, if it is one: the batch engine can then run
    /// its members side by side in SIMD lanes when they are all state feedback.
    fn as_population(&self) -> Option<&population::Population> {
        None
    }
    /// Whether its instances also give a generalized force on the coordinates
    /// ([`ControllerInstance::generalized_force`]), which the batch engine then adds to the
    /// dynamics (`M qdd + h = B u + f`); only a disturbance wrapper does.
    fn has_generalized_force(&self) -> bool {
        false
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
    /// The generalized force `f` `(nq,)` held over the control period of the last
    /// [`control`](Self::control) call, if the controller
    /// [`has_generalized_force`](Controller::has_generalized_force); `None` otherwise.
    fn generalized_force(&self) -> Option<&[f64]> {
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
