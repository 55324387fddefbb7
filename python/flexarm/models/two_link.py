"""The rigid two-link arm (mirrors `flexcore::model::two_link`): `TwoLinkParams`,
`TwoLinkArm`, and `Acrobot` / `Pendubot` with their actuation fixed. Defaults and presets come
from the Rust schema; Rust checks every value."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .. import _flexpy
from .base import Model, _listed, _tuples, schema_defaults

_TWO_LINK = schema_defaults("two_link")


@dataclasses.dataclass(frozen=True, eq=True)
class TwoLinkParams:
    """Parameters of the rigid two-link planar arm (SI units). Defaults come from the Rust
    schema (`flexarm._flexpy.schema("two_link")`).

    `lc*` default to mid-link (`l / 2`) and `I*` to a slender rod's `m l^2 / 12` when not given
    (derived in Rust).
    """

    m1: float = _TWO_LINK["m1"]
    m2: float = _TWO_LINK["m2"]
    l1: float = _TWO_LINK["l1"]
    l2: float = _TWO_LINK["l2"]
    lc1: float | None = _TWO_LINK["lc1"]
    lc2: float | None = _TWO_LINK["lc2"]
    I1: float | None = _TWO_LINK["I1"]
    I2: float | None = _TWO_LINK["I2"]
    b1: float = _TWO_LINK["b1"]
    b2: float = _TWO_LINK["b2"]
    gravity: tuple[float, float] = _TWO_LINK["gravity"]
    actuated: tuple[bool, bool] = _TWO_LINK["actuated"]
    gear: tuple[float, float] = _TWO_LINK["gear"]
    rotor_inertia: tuple[float, float] = _TWO_LINK["rotor_inertia"]
    coulomb: tuple[float, float] = _TWO_LINK["coulomb"]
    stribeck: tuple[float, float] = _TWO_LINK["stribeck"]
    stribeck_velocity: tuple[float, float] = _TWO_LINK["stribeck_velocity"]
    friction_smoothing: float = _TWO_LINK["friction_smoothing"]
    limit_lower: tuple[float, float] = _TWO_LINK["limit_lower"]
    limit_upper: tuple[float, float] = _TWO_LINK["limit_upper"]
    limit_stiffness: tuple[float, float] = _TWO_LINK["limit_stiffness"]
    limit_damping: tuple[float, float] = _TWO_LINK["limit_damping"]
    input_type: str = _TWO_LINK["input_type"]
    torque_constant: tuple[float, float] = _TWO_LINK["torque_constant"]
    back_emf: tuple[float, float] = _TWO_LINK["back_emf"]
    resistance: tuple[float, float] = _TWO_LINK["resistance"]
    inductance: tuple[float, float] = _TWO_LINK["inductance"]
    input_min: tuple[float, float] = _TWO_LINK["input_min"]
    input_max: tuple[float, float] = _TWO_LINK["input_max"]
    input_delay: int = _TWO_LINK["input_delay"]

    def resolved(self) -> dict[str, Any]:
        """Every parameter with the derived ones filled in (by Rust, as the model does)."""
        return _tuples(_flexpy.build_model("two_link", self._given()).parameters())

    def _given(self) -> dict[str, Any]:
        """The parameters as given, tuples and arrays as lists (`None` for a derived one:
        Rust derives it). Rust checks every type, size and value, naming the field
        (`m1 must be a number, got str 'heavy'`, `gear = [1.0] is invalid: expected a
        2-vector of numbers`)."""
        return {f.name: _listed(getattr(self, f.name)) for f in dataclasses.fields(self)}


class TwoLinkArm(Model):
    """Rigid two-link planar arm in closed form (Acrobot, Pendubot or fully actuated).

    Parameters (SI): link masses `m1, m2` (kg), lengths `l1, l2` (m), centre-of-mass
    distances `lc1, lc2` from each joint (m), inertias `I1, I2` about the centres of mass
    (kg m^2), joint viscous friction `b1, b2` (N m s/rad), `gravity` vector (m/s^2), which
    joints are `actuated`; per joint the motor's `gear` ratio `n` (joint torque `n u`) and
    `rotor_inertia` `J_m` (kg m^2, motor side; `n^2 J_m` is added to the joint's diagonal of
    `M`, as MuJoCo's `armature`); Coulomb and Stribeck friction per joint (`coulomb` `F_c`,
    `stribeck` `F_s`, N m; `stribeck_velocity` `v_s`, rad/s; `friction_smoothing` `eps`,
    rad/s: `tau_f = (F_c + F_s exp(-(v/v_s)^2)) tanh(v/eps)`), and joint stops per joint
    (`limit_lower`, `limit_upper` rad, `-inf`/`inf` for none; `limit_stiffness` N m/rad,
    `limit_damping` N m s/rad: a one-sided spring-damper); `input_type="voltage"` makes the
    inputs DC-motor voltages (V; `torque_constant` N m/A, `back_emf` V s/rad, `resistance`
    ohm per joint; `inductance` H: with `L > 0` the actuated joints' motor currents are states
    after the velocities, `x = [q, qdot, i]`, `L di/dt = V - R i - K_e n qdot`); actuator
    limits `input_min`, `input_max` per joint (the input's units, `-inf`/`inf` for none: the
    engine clamps the command and records the applied input) and a
    pure `input_delay` in whole control periods (zero input until the first command arrives);
    see `docs/real_arms.md`.
    Defaults, bounds and presets come from the Rust schema; Rust checks every value.
    """

    _KIND = "two_link"

    def __init__(self, params: TwoLinkParams | None = None, **kwargs: Any) -> None:
        if params is None:
            params = TwoLinkParams(**kwargs)
        elif kwargs:
            params = dataclasses.replace(params, **kwargs)
        self.params = params
        self._native = _flexpy.build_model(self._KIND, params._given())

    def replace(self, **changes: Any) -> TwoLinkArm:
        """A copy with some parameters changed (for parameter sweeps)."""
        return type(self)(dataclasses.replace(self.params, **changes))

    def upright(self) -> np.ndarray:
        """The upright equilibrium state `(pi, 0, 0, 0)` (`(nx,)`: zero currents after the
        velocities with motor inductance)."""
        x = np.zeros(self.nx)
        x[0] = math.pi
        return x

    def hanging(self) -> np.ndarray:
        """The hanging-down equilibrium state `(0, 0, 0, 0)` (`(nx,)`)."""
        return np.zeros(self.nx)

    # Named parameter sets (numbers in Rust: `flexcore::model::two_link`) --------------------
    @classmethod
    def _preset(cls, name: str, changes: dict[str, Any]) -> TwoLinkArm:
        p = TwoLinkParams(**_tuples(_flexpy.preset(cls._KIND, name)))
        # The changes go in as keyword arguments, so a kind that fixes its actuation refuses
        # `actuated=` it cannot honour (as its constructor does) instead of overriding it.
        return cls(p, **changes)

    @classmethod
    def seed(cls, **changes: Any) -> TwoLinkArm:
        """The seed text's Acrobot: point masses of 8 kg at the link ends, l1 = 0.5 m,
        l2 = 1 m, g = 10 m/s^2. Its example equilibrium theta = 0 is our upright (pi, 0)."""
        return cls._preset("seed", changes)

    @classmethod
    def spong1995(cls, **changes: Any) -> TwoLinkArm:
        """Spong (1995), The swing up control problem for the Acrobot."""
        return cls._preset("spong1995", changes)

    @classmethod
    def gymnasium(cls, **changes: Any) -> TwoLinkArm:
        """gymnasium's Acrobot-v1 "book" dynamics (unit masses and lengths, LINK_MOI = 1)."""
        return cls._preset("gymnasium", changes)

    @classmethod
    def drake(cls, **changes: Any) -> TwoLinkArm:
        """Drake's `AcrobotPlant` defaults: Spong's 1995 arm with `b1 = b2 = 0.1 N m s/rad`
        and `g = 9.81 m/s^2`."""
        return cls._preset("drake", changes)

    @classmethod
    def dm_control(cls, **changes: Any) -> TwoLinkArm:
        """dm_control's acrobot: capsule links `m = 1 kg`, `l = 1 m`, `lc = 0.5 m`,
        `I1 = 0.0955703`, `I2 = 0.0953037 kg m^2`, `b = 0.05 N m s/rad`, `g = 9.81 m/s^2`,
        motor gear 2 (its control `u` in [-1, 1] is this arm's input, torque `2 u`)."""
        return cls._preset("dm_control", changes)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"


class _FixedActuation(TwoLinkArm):
    """A two-link arm whose actuation the kind fixes: the pattern is filled in unless given
    (Rust rejects a different one, naming it)."""

    _ACTUATED: tuple[bool, bool]

    def __init__(self, params: TwoLinkParams | None = None, **kwargs: Any) -> None:
        if "actuated" not in kwargs:
            kwargs["actuated"] = self._ACTUATED
        super().__init__(params, **kwargs)


class Acrobot(_FixedActuation):
    """Two-link arm actuated at the elbow only."""

    _KIND = "acrobot"
    _ACTUATED = (False, True)


class Pendubot(_FixedActuation):
    """Two-link arm actuated at the shoulder only."""

    _KIND = "pendubot"
    _ACTUATED = (True, False)


__all__ = ["Acrobot", "Pendubot", "TwoLinkArm", "TwoLinkParams"]
