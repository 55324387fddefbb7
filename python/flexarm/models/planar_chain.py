"""Planar chains of rigid and flexible links (mirrors `flexcore::model::planar_chain` and
`chain_link`): `Link`, `PlanarChain`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import _flexpy
from .base import LinkedModel, _listed, schema_defaults
from .modal import _damping, _explicit


def _link_defaults() -> dict[str, Any]:
    for p in _flexpy.schema("planar_chain")["params"]:
        if p["name"] == "links":
            return {q["name"]: q["default"] for q in p["schema"]["params"]}
    raise AssertionError("the planar_chain schema has links")


_LINK = _link_defaults()
_CHAIN = schema_defaults("planar_chain")


def _drive_settings(friction_smoothing: Any, input_type: Any, input_delay: Any) -> dict[str, Any]:
    """The chain-level drive parameters as given (Rust checks them, naming the field)."""
    return {
        "friction_smoothing": friction_smoothing,
        "input_type": input_type,
        "input_delay": input_delay,
    }


@dataclasses.dataclass(frozen=True)
class Link:
    """One link of a `PlanarChain` with its joint (at the link's base) and tip payload.

    Build with `Link.rigid(...)`, `Link.flexible(...)` or `Link.from_modal(...)`; modify with
    `.passive()`, `.with_payload(mass, inertia)`, `.replace(**changes)`.

    The joint's drive (all off by default; docs/real_arms.md): the motor's `gear` ratio `n`
    (joint torque `n u`) and `rotor_inertia` `J_m` (kg m^2, motor side: `n^2 J_m` joins the
    diagonal of `M`); Coulomb and Stribeck friction (`coulomb` `F_c`, `stribeck` `F_s`, N m;
    `stribeck_velocity` `v_s`, rad/s; the chain's `friction_smoothing`); stops
    (`limit_lower`, `limit_upper` rad, `-inf`/`inf` for none; `limit_stiffness` N m/rad,
    `limit_damping` N m s/rad); with the chain's `input_type="voltage"` the DC motor's
    `torque_constant` (N m/A), `back_emf` (V s/rad), `resistance` (ohm) and `inductance` (H;
    `L > 0` on every actuated joint: the motor currents are states after the velocities,
    `x = [q, qdot, i]`, named `i<joint>`); actuator limits
    `input_min`, `input_max` (the input's units). In a `FlexibleJointArm` the gear, rotor,
    motor and input limits act on the joint's motor angle, the friction and stops on the link
    angle.
    """

    body: str = _LINK["body"]
    length: float | None = _LINK["length"]
    mass: float | None = _LINK["mass"]
    com: float | None = _LINK["com"]
    inertia: float | None = _LINK["inertia"]
    linear_density: float | None = _LINK["linear_density"]
    flexural_rigidity: float | None = _LINK["flexural_rigidity"]
    modes: int = _LINK["modes"]
    boundary: str = _LINK["boundary"]
    damping_ratio: float | tuple[float, ...] = _LINK["damping_ratio"]
    modal: Mapping[str, Any] | None = _LINK["modal"]
    joint_inertia: float = _LINK["joint_inertia"]
    tip_mass: float = _LINK["tip_mass"]
    tip_inertia: float = _LINK["tip_inertia"]
    joint_friction: float = _LINK["joint_friction"]
    actuated: bool = _LINK["actuated"]
    gear: float = _LINK["gear"]
    rotor_inertia: float = _LINK["rotor_inertia"]
    coulomb: float = _LINK["coulomb"]
    stribeck: float = _LINK["stribeck"]
    stribeck_velocity: float = _LINK["stribeck_velocity"]
    limit_lower: float = _LINK["limit_lower"]
    limit_upper: float = _LINK["limit_upper"]
    limit_stiffness: float = _LINK["limit_stiffness"]
    limit_damping: float = _LINK["limit_damping"]
    torque_constant: float = _LINK["torque_constant"]
    back_emf: float = _LINK["back_emf"]
    resistance: float = _LINK["resistance"]
    inductance: float = _LINK["inductance"]
    input_min: float = _LINK["input_min"]
    input_max: float = _LINK["input_max"]

    @classmethod
    def rigid(
        cls,
        mass: float,
        length: float,
        com: float | None = None,
        inertia: float | None = None,
        **options: Any,
    ) -> Link:
        """A rigid link: `mass` (kg), `length` (m), centre of mass `com` from the joint (m,
        default mid-link), `inertia` about the centre of mass (kg m^2, default a slender rod's
        `m l^2 / 12`). Options: `joint_inertia`, `tip_mass`, `tip_inertia`, `joint_friction`,
        `actuated`."""
        return cls(body="rigid", mass=mass, length=length, com=com, inertia=inertia, **options)

    @classmethod
    def flexible(
        cls,
        length: float,
        linear_density: float,
        flexural_rigidity: float,
        modes: int = _LINK["modes"],
        **options: Any,
    ) -> Link:
        """A uniform flexible link (`length` m, `linear_density` kg/m, `flexural_rigidity`
        N m^2, `modes` assumed modes). Options: `boundary` (`"clamped_free"` default, or
        `"clamped_mass"` with this link's payload), `damping_ratio`, `joint_inertia`,
        `tip_mass`, `tip_inertia`, `joint_friction`, `actuated`."""
        return cls(
            body="flexible", length=length, linear_density=linear_density,
            flexural_rigidity=flexural_rigidity, modes=modes, **options,
        )  # fmt: skip

    @classmethod
    def from_modal(cls, modal: Mapping[str, Any], **options: Any) -> Link:
        """A flexible link from explicit modal arrays (`modal_parts(...)` fields)."""
        return cls(body="flexible", modal=modal, **options)

    def passive(self) -> Link:
        """The same link with an unactuated joint."""
        return dataclasses.replace(self, actuated=False)

    def with_payload(self, mass: float, inertia: float = 0.0) -> Link:
        """The same link with a tip payload (kg, kg m^2)."""
        return dataclasses.replace(self, tip_mass=mass, tip_inertia=inertia)

    def replace(self, **changes: Any) -> Link:
        return dataclasses.replace(self, **changes)

    def spec(self) -> dict[str, Any]:
        """The native description (a dict of plain values; unset parameters left out, so
        that Rust fills in its defaults and derived values)."""
        spec = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.modal is not None:
            spec["modal"] = _explicit(self.modal)
        spec["damping_ratio"] = _damping(self.damping_ratio)
        return {k: v for k, v in spec.items() if v is not None}

    def _resolved(self, params: Mapping[str, Any]) -> Link:
        """This link with the values Rust derived (`com`, `inertia` of a rigid link)."""
        derived = {k: params[k] for k in ("com", "inertia") if k in params}
        return dataclasses.replace(self, **derived) if derived else self

    @property
    def n_modes(self) -> int:
        if self.body == "rigid":
            return 0
        if self.modal is not None:
            return int(np.asarray(self.modal["modal_mass"]).shape[0])
        return int(self.modes)


def _links(links: Any, actuated: Any) -> tuple[Link, ...]:
    if isinstance(links, Link):
        links = [links]
    if not isinstance(links, Sequence) or not links:
        raise ValueError("links must be a non-empty list of fa.Link")
    for i, link in enumerate(links):
        if not isinstance(link, Link):
            raise TypeError(f"links[{i}] must be a fa.Link, got {type(link).__name__}")
    links = tuple(links)
    if actuated is not None:
        try:
            flags = list(actuated)
        except TypeError:
            raise TypeError(
                f"actuated must be one bool per link, got {type(actuated).__name__}"
            ) from None
        if len(flags) != len(links):
            raise ValueError(f"actuated has {len(flags)} entries but there are {len(links)} links")
        links = tuple(
            dataclasses.replace(link, actuated=bool(a))
            for link, a in zip(links, flags, strict=True)
        )
    return links


def _resolved_gravity(native: _flexpy.Model) -> tuple[float, float]:
    """The gravity vector the native model was built with (m/s^2; Rust checked it)."""
    gx, gy = native.parameters()["gravity"]
    return (gx, gy)


class PlanarChain(LinkedModel):
    """A planar chain of rigid and flexible links (assumed modes, De Luca-Siciliano kinematics:
    each link clamped to the deformed tip of the previous one), any pattern of actuated and
    passive joints. `gravity` is a vector (m/s^2), default `(0, -9.81)`; `actuated` (one bool
    per link) overrides the links' own flags. `centrifugal_stiffening` (off by default) stiffens
    each flexible link by the centrifugal pull of its own mass, its payload and the links beyond
    it, straight, turning with the link's base (for one link: the single `FlexibleLink`'s
    stiffening; not validated for longer chains).

    `q = [joint angles (one per link), modal coordinates link by link]`; one input per actuated
    joint, in joint order.

    The joints' drives are the links' (`Link.gear`, `coulomb`, `limit_lower`, ...); the chain
    holds `friction_smoothing` (rad/s, the `tanh` velocity scale of the Coulomb and Stribeck
    friction), `input_type` (`"torque"`, or `"voltage"`: every input a DC motor's voltage)
    and `input_delay` (whole control periods); docs/real_arms.md.
    """

    def __init__(
        self,
        links: Sequence[Link] | Link,
        gravity: Sequence[float] = (0.0, -9.81),
        actuated: Sequence[bool] | None = None,
        centrifugal_stiffening: bool = False,
        friction_smoothing: float = _CHAIN["friction_smoothing"],
        input_type: str = _CHAIN["input_type"],
        input_delay: int = _CHAIN["input_delay"],
    ) -> None:
        self.links = _links(links, actuated)
        self.centrifugal_stiffening = bool(centrifugal_stiffening)
        self.drive = _drive_settings(friction_smoothing, input_type, input_delay)
        self._native = _flexpy.build_model(
            "planar_chain",
            {
                "links": [link.spec() for link in self.links],
                "gravity": _listed(gravity),
                "centrifugal_stiffening": self.centrifugal_stiffening,
                **self.drive,
            },
        )
        self.gravity = _resolved_gravity(self._native)
        resolved = self._native.parameters()["links"]
        self.links = tuple(link._resolved(r) for link, r in zip(self.links, resolved, strict=True))

    def replace(self, **changes: Any) -> PlanarChain:
        """A copy with `links`, `gravity`, `actuated`, `centrifugal_stiffening` or a drive
        setting (`friction_smoothing`, `input_type`, `input_delay`) changed."""
        args: dict[str, Any] = {
            "links": self.links,
            "gravity": self.gravity,
            "actuated": None,
            "centrifugal_stiffening": self.centrifugal_stiffening,
            **self.drive,
        }
        unknown = set(changes) - set(args)
        if unknown:
            raise TypeError(f"unknown PlanarChain parameters {sorted(unknown)}")
        args.update(changes)
        return type(self)(**args)

    def replace_link(self, index: int, **changes: Any) -> PlanarChain:
        """A copy with link `index` changed (e.g. `replace_link(-1, tip_mass=0.5)`)."""
        links = list(self.links)
        links[index] = dataclasses.replace(links[index], **changes)
        return self.replace(links=links)

    def coordinate_names(self) -> list[str]:
        names = [f"theta{i + 1}" for i in range(len(self.links))]
        for i, link in enumerate(self.links):
            names += [f"delta{i + 1}_{k + 1}" for k in range(link.n_modes)]
        return names

    def input_names(self) -> list[str]:
        return [f"tau{i + 1}" for i, link in enumerate(self.links) if link.actuated]

    def __repr__(self) -> str:
        return f"PlanarChain(links={list(self.links)}, gravity={self.gravity})"


__all__ = ["Link", "PlanarChain"]
