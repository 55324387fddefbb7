"""Controllers: plain Python descriptions that build their Rust twins for a model.

A controller object is independent of any model until `flexarm.rollout` calls its
`build(model)`, which returns the native controller (model-based laws carry a copy of the
model they were built for). The native kinds are described once in Rust
(`flexcore::control::KINDS`): each class here names its `kind`, and `Class.schema()` (or
`flexarm._flexpy.controller_schema(kind)`) gives its parameters with units, defaults and
bounds. One module per family, as in `flexcore::control`: `basic`, `pd`, `computed_torque`,
`pfl`, `swing_up`, `backstepping`, `combinators`, `observer`, `shaping`.

* Basic: `ZeroInput`, `OpenLoop(u)`, `StateFeedback(K, x_ref, u_ff, u_max, wrap_angles)`,
  `Callback(fn)` (a Python callable `(t, x (N, nx)) -> u (N, nu)` on the whole batch).
* Tracking a `flexarm.references.Reference` (or a set point): `JointPD` (collocated PD,
  optional gravity compensation), `ComputedTorque` (the seed's law on the rigid model),
  `CollocatedPFL` / `NonCollocatedPFL` (Spong 1994 partial feedback linearization);
  `JointPDStrainFeedback` (a flexible link's joint PD plus tip-deflection feedback).
* Underactuated: `EnergySwingUp`, `swing_up_and_balance(model, u_max=20)` (swing-up + LQR
  catch), `SeedBackstepping` (the seed's sketch; shows why it cannot balance).
* `FlexibleJointBackstepping` (Spong's elastic joint, strict-feedback form).
* Combinators: `Saturated(inner, u_max)`, `Switching(first, second, condition)` with
  `ball(...)` / `quadratic(...)` regions.
* Output feedback: `LuenbergerObserver` (alias `Observer`), `observer_gain` (python-control
  `place` / `lqe`), `LuenbergerObserver.from_statespace(sys, plant, K, ...)`.
* Gain design: `actuated_joints(model)`, `pd_gains(w, z, n, inertia)`, `joint_inertia(model,
  q, joints)`, `select_joints`, `JointPD.from_natural_frequency`,
  `ComputedTorque.from_natural_frequency`, `CollocatedPFL.from_natural_frequency`,
  `StateFeedback.lqr(model, x_eq, Q, R)`, `Saturated.limit(ctrl, u_max, nu)`.
* Intelligent: `MLP` (neural-network policy, weights from numpy, `.npz` load/save), `Fuzzy`
  (Takagi-Sugeno / Mamdani rule bases as arrays), `triangular_partition`.
* `Population(members, rollouts_per_member)`: one member per group of rollouts (a tuner's
  generation in one batch).
* Tip tracking (issue 16): `TrajectoryTracking` (feedforward plus feedback along a stable
  inverse from `flexarm.inversion`), `OutputLinearization` (`y'' = v` on `y = C q`), `LQI`
  (integral action with anti-windup), `PID` (per input, derivative filter, anti-windup),
  `Disturbed(inner, [Step, Pulse, Noise], seed)`; `SensorActuator(inner, quantization,
  input_delay)` (a quantized measurement, an input applied whole control periods late).
* Input shaping: `Shaper`, `ZVShaper(omega_n, zeta)`, `ZVDShaper(omega_n, zeta)`; shape a
  reference with `reference.shaped(shaper)`.
"""

from __future__ import annotations

from ..references import Reference, Shaper
from ._base import Controller, NativeController
from ._gains import actuated_joints, joint_inertia, pd_gains, select_joints
from .backstepping import FlexibleJointBackstepping, SeedBackstepping
from .basic import Callback, OpenLoop, StateFeedback, ZeroInput, equilibrium_residual
from .combinators import Saturated, SwitchCondition, Switching, ball, quadratic
from .computed_torque import ComputedTorque
from .disturbance import Disturbed, Noise, Pulse, Step
from .fuzzy import Fuzzy, triangular_partition
from .integral import LQI
from .io_linearization import OutputLinearization, output_map
from .mlp import MLP
from .observer import LuenbergerObserver, Observer, observer_gain
from .pd import JointPD, JointPDStrainFeedback
from .pfl import CollocatedPFL, NonCollocatedPFL
from .pid import PID
from .population import Population
from .sensor_actuator import SensorActuator
from .shaping import ZVDShaper, ZVShaper
from .swing_up import EnergySwingUp, swing_up_and_balance
from .tracking import TrajectoryTracking

__all__ = [
    "Callback",
    "CollocatedPFL",
    "ComputedTorque",
    "Controller",
    "Disturbed",
    "EnergySwingUp",
    "FlexibleJointBackstepping",
    "Fuzzy",
    "JointPD",
    "JointPDStrainFeedback",
    "LQI",
    "PID",
    "LuenbergerObserver",
    "MLP",
    "NativeController",
    "Noise",
    "NonCollocatedPFL",
    "Observer",
    "OpenLoop",
    "OutputLinearization",
    "Population",
    "Pulse",
    "Reference",
    "Saturated",
    "SensorActuator",
    "SeedBackstepping",
    "Shaper",
    "StateFeedback",
    "Step",
    "SwitchCondition",
    "Switching",
    "TrajectoryTracking",
    "ZVDShaper",
    "ZVShaper",
    "ZeroInput",
    "actuated_joints",
    "ball",
    "equilibrium_residual",
    "joint_inertia",
    "observer_gain",
    "output_map",
    "pd_gains",
    "quadratic",
    "select_joints",
    "swing_up_and_balance",
    "triangular_partition",
]
