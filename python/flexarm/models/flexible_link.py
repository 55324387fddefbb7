"""The single flexible link on an actuated hub (mirrors `flexcore::model::flexible_link`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import _flexpy
from .base import LinkedModel, _listed, schema_defaults
from .modal import _damping, _explicit, _is_real

_LINK1 = schema_defaults("flexible_link")
# The hub drive's parameters (`flexcore::model::joint_extras`), passed on as given.
_DRIVE = (
    "gear", "rotor_inertia", "coulomb", "stribeck", "stribeck_velocity", "limit_lower",
    "limit_upper", "limit_stiffness", "limit_damping", "torque_constant", "back_emf",
    "resistance", "inductance", "input_min", "input_max", "friction_smoothing", "input_type",
    "input_delay",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class FlexibleLinkParams:
    """Parameters of `FlexibleLink` (SI units); see its docstring. Defaults come from the Rust
    schema (`flexarm._flexpy.schema("flexible_link")`)."""

    length: float | None = _LINK1["length"]
    linear_density: float | None = _LINK1["linear_density"]
    flexural_rigidity: float | None = _LINK1["flexural_rigidity"]
    hub_inertia: float = _LINK1["hub_inertia"]
    tip_mass: float = _LINK1["tip_mass"]
    tip_inertia: float = _LINK1["tip_inertia"]
    modes: int = _LINK1["modes"]
    damping_ratio: float | tuple[float, ...] = _LINK1["damping_ratio"]
    gravity: float | tuple[float, float] = _LINK1["gravity"]
    boundary: str = _LINK1["boundary"]
    centrifugal_stiffening: bool = _LINK1["centrifugal_stiffening"]
    hub_friction: float = _LINK1["hub_friction"]
    modal: Mapping[str, Any] | None = _LINK1["modal"]
    second_order: bool = _LINK1["second_order"]
    exact_kinematics: bool = _LINK1["exact_kinematics"]
    gear: float = _LINK1["gear"]
    rotor_inertia: float = _LINK1["rotor_inertia"]
    coulomb: float = _LINK1["coulomb"]
    stribeck: float = _LINK1["stribeck"]
    stribeck_velocity: float = _LINK1["stribeck_velocity"]
    limit_lower: float = _LINK1["limit_lower"]
    limit_upper: float = _LINK1["limit_upper"]
    limit_stiffness: float = _LINK1["limit_stiffness"]
    limit_damping: float = _LINK1["limit_damping"]
    torque_constant: float = _LINK1["torque_constant"]
    back_emf: float = _LINK1["back_emf"]
    resistance: float = _LINK1["resistance"]
    inductance: float = _LINK1["inductance"]
    input_min: float = _LINK1["input_min"]
    input_max: float = _LINK1["input_max"]
    friction_smoothing: float = _LINK1["friction_smoothing"]
    input_type: str = _LINK1["input_type"]
    input_delay: int = _LINK1["input_delay"]


def _gravity_vector_or_g(g: Any) -> Any:
    """A bare number `g` as the vector `(0, -g)` (m/s^2) it is shorthand for; a sequence as a
    list (Rust checks it is a 2-vector of numbers, naming `gravity`)."""
    if _is_real(g):
        return [0.0, -float(g)]
    return _listed(g)


class FlexibleLink(LinkedModel):
    """The classic single flexible link on an actuated hub (assumed modes, closed form).

    `FlexibleLink(length, linear_density, flexural_rigidity, hub_inertia, tip_mass, ...)`
    (positional or keyword, in `FlexibleLinkParams` order), or `FlexibleLink(params, **changes)`.

    `length` (m), `linear_density` (kg/m), `flexural_rigidity` (N m^2) of a uniform beam;
    `hub_inertia` (kg m^2); tip payload `tip_mass` (kg) and `tip_inertia` (kg m^2, about the
    payload's centre, turning with the tip tangent); `modes` assumed modes from the `boundary`
    eigenproblem (`"clamped_mass"`, default: the cantilever with this payload; or
    `"clamped_free"`); modal `damping_ratio` (one for all modes or one per mode); hub viscous
    `hub_friction` (N m s/rad); `centrifugal_stiffening` (on by default: physically right for a
    rotating link; off only to compare with the classical linear models or `PlanarChain`,
    which omit it); `second_order` (off by default: also keep the foreshortening of the beam
    and of the payload in the kinetic energy and under gravity, for tip slopes up to about
    0.5 rad; needs `centrifugal_stiffening` and a uniform beam; docs/large_deflection.md);
    `exact_kinematics` (off by default; with `second_order`: the exact inextensible shortening
    and curvature instead of their second-order truncation, for slopes up to 90 degrees).

    The hub's drive (all off by default; docs/real_arms.md): the motor's `gear` ratio `n`
    (hub torque `n u`) and `rotor_inertia` `J_m` (kg m^2, motor side: `n^2 J_m` joins the
    hub's inertia); Coulomb and Stribeck friction (`coulomb` `F_c`, `stribeck` `F_s`, N m;
    `stribeck_velocity` `v_s`, rad/s; `friction_smoothing` `eps`, rad/s:
    `tau_f = (F_c + F_s exp(-(v/v_s)^2)) tanh(v/eps)`); hub stops (`limit_lower`,
    `limit_upper` rad, `-inf`/`inf` for none; `limit_stiffness` N m/rad, `limit_damping`
    N m s/rad); `input_type="voltage"` makes the input the DC motor's voltage (V;
    `torque_constant` N m/A, `back_emf` V s/rad, `resistance` ohm; `inductance` H: with
    `L > 0` the motor current is a state after the velocities, `x = [q, qdot, i1]`,
    `L di/dt = V - R i - K_e n thetadot`); actuator limits `input_min`, `input_max` (the
    input's units) and a pure `input_delay` in whole control periods. With any term that
    changes the dynamics the model leaves its SIMD lanes.

    `gravity` is a vector `(g_x, g_y)` (m/s^2, any direction in the plane); a bare number `g`
    is shorthand for `(0, -g)`. It defaults to `(0, 0)`: the classic one-link flexible arm
    (Cannon and Schmitz 1984; De Luca and Siciliano) moves in a horizontal plane, and the
    model neglects the axial foreshortening through which gravity would stiffen or soften a
    vertical link, so a vertical link under gravity is only approximate here. (`PlanarChain`
    defaults to `(0, -9.81)` as docs/design.md asks.) Defaults and the `classic` preset come from
    the Rust schema; Rust checks every value.

    State `x = [theta, delta_1..delta_n, thetadot, deltadot_1..]`; one input, the hub torque.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if args and isinstance(args[0], FlexibleLinkParams):
            if len(args) > 1:
                raise TypeError("FlexibleLink(params, **changes) takes no other positional values")
            params = dataclasses.replace(args[0], **kwargs) if kwargs else args[0]
        else:
            params = FlexibleLinkParams(*args, **kwargs)
        self.params = params
        p = params
        # Types and values are Rust's to check, naming the field (an explicit `None` for a
        # parameter with a default too: `boundary must be a string: ..., got NoneType None`).
        given: dict[str, Any] = {
            "length": p.length,
            "linear_density": p.linear_density,
            "flexural_rigidity": p.flexural_rigidity,
            "modes": p.modes,
            "boundary": p.boundary,
            "damping_ratio": _damping(p.damping_ratio),
            "gravity": _gravity_vector_or_g(p.gravity),
            "centrifugal_stiffening": bool(p.centrifugal_stiffening),
            "second_order": bool(p.second_order),
            "exact_kinematics": bool(p.exact_kinematics),
            "modal": None if p.modal is None else _explicit(p.modal),
        }
        for name in ("hub_inertia", "tip_mass", "tip_inertia", "hub_friction", *_DRIVE):
            given[name] = getattr(p, name)
        self._native = _flexpy.build_model("flexible_link", given)

    @classmethod
    def classic(cls, **changes: Any) -> FlexibleLink:
        """The classic horizontal link (Rust preset `classic`): 1 m of 1 kg/m with
        EI = 10 N m^2 on a 0.1 kg m^2 hub, 0.1 kg payload, three clamped-mass modes with 1 %
        damping."""
        p = {k: tuple(v) if isinstance(v, list) else v
             for k, v in _flexpy.preset("flexible_link", "classic").items()}  # fmt: skip
        return cls(FlexibleLinkParams(**{**p, **changes}))

    @classmethod
    def from_modal(cls, modal: Mapping[str, Any], **kwargs: Any) -> FlexibleLink:
        """A link from explicit modal arrays (the fields of `modal_parts(...)`), e.g. computed
        by finite elements for a non-uniform beam. Other parameters as in the constructor."""
        return cls(FlexibleLinkParams(modal=modal, **kwargs))

    def replace(self, **changes: Any) -> FlexibleLink:
        """A copy with some parameters changed (per-rollout parameter sets)."""
        return type(self)(dataclasses.replace(self.params, **changes))

    @property
    def n_modes(self) -> int:
        return self.nq - 1

    def hanging(self) -> np.ndarray:
        """The rest state `(nx,)` of zeros: hanging straight down under gravity (no transverse
        load on the beam), and an equilibrium at any angle for a horizontal arm."""
        return np.zeros(self.nx)

    def __repr__(self) -> str:
        return f"FlexibleLink({self.params})"


__all__ = ["FlexibleLink", "FlexibleLinkParams"]
