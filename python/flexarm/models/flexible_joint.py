"""Spong's flexible-joint arm (mirrors `flexcore::model::flexible_joint`): `ElasticJoint`,
`FlexibleJointArm`."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from .. import _flexpy
from .base import LinkedModel, _listed, schema_defaults
from .planar_chain import Link, _drive_settings, _links, _resolved_gravity

_ARM = schema_defaults("flexible_joint_arm")


@dataclasses.dataclass(frozen=True)
class ElasticJoint:
    """The elastic transmission of one joint: `motor_inertia` reflected to the joint side
    (kg m^2, > 0), torsional `stiffness` (N m/rad, > 0), `damping` (N m s/rad) and
    `motor_friction` (N m s/rad); Coulomb and Stribeck friction on the motor angle (the gearbox
    side, as on the Quanser-type bench), the model of the joint friction: `motor_coulomb`
    `F_c`, `motor_stribeck` `F_s` (N m), `motor_stribeck_velocity` `v_s` (rad/s), with the
    arm's `friction_smoothing`."""

    motor_inertia: float
    stiffness: float
    damping: float = 0.0
    motor_friction: float = 0.0
    motor_coulomb: float = 0.0
    motor_stribeck: float = 0.0
    motor_stribeck_velocity: float = 0.1


class FlexibleJointArm(LinkedModel):
    """Spong's (1987) flexible-joint arm: a chain of rigid `links` driven through elastic
    `joints` (one `ElasticJoint` per link; every motor is an input). `gravity` is a vector,
    default `(0, -9.81)`. `q = [link angles (n), motor angles (n)]`, inputs the motor torques.

    Drives come from the links (`Link.gear`, `coulomb`, ...; docs/real_arms.md): gear, rotor
    inertia, DC motor and input limits act on the motor angle (`n^2 J_m` joins
    `motor_inertia`), Coulomb and Stribeck friction and stops on the link angle;
    `friction_smoothing` (rad/s), `input_type` (`"torque"` or `"voltage"`) and `input_delay`
    (control periods) as for `PlanarChain`.
    """

    def __init__(
        self,
        links: Sequence[Link] | Link,
        joints: Sequence[ElasticJoint] | ElasticJoint,
        gravity: Sequence[float] = (0.0, -9.81),
        friction_smoothing: float = _ARM["friction_smoothing"],
        input_type: str = _ARM["input_type"],
        input_delay: int = _ARM["input_delay"],
    ) -> None:
        self.links = _links(links, None)
        if isinstance(joints, ElasticJoint):
            joints = [joints]
        self.joints = tuple(joints)
        self.drive = _drive_settings(friction_smoothing, input_type, input_delay)
        for i, j in enumerate(self.joints):
            if not isinstance(j, ElasticJoint):
                raise TypeError(f"joints[{i}] must be a fa.ElasticJoint, got {type(j).__name__}")
        self._native = _flexpy.build_model(
            "flexible_joint_arm",
            {
                "links": [link.spec() for link in self.links],
                "joints": [dataclasses.asdict(j) for j in self.joints],
                "gravity": _listed(gravity),
                **self.drive,
            },
        )
        self.gravity = _resolved_gravity(self._native)
        resolved = self._native.parameters()["links"]
        self.links = tuple(link._resolved(r) for link, r in zip(self.links, resolved, strict=True))

    @classmethod
    def single_link(
        cls,
        mass: float,
        length: float,
        motor_inertia: float,
        stiffness: float,
        com: float | None = None,
        inertia: float | None = None,
        damping: float = 0.0,
        motor_friction: float = 0.0,
        gravity: Sequence[float] = (0.0, -9.81),
    ) -> FlexibleJointArm:
        """The single-link benchmark `I q1dd + m g lc sin q1 + k (q1 - q2) = 0`,
        `J q2dd - k (q1 - q2) = u`."""
        return cls(
            [Link.rigid(mass, length, com, inertia)],
            [ElasticJoint(motor_inertia, stiffness, damping, motor_friction)],
            gravity,
        )

    def replace(self, **changes: Any) -> FlexibleJointArm:
        """A copy with `links`, `joints`, `gravity` or a drive setting changed."""
        args: dict[str, Any] = {
            "links": self.links, "joints": self.joints, "gravity": self.gravity, **self.drive,
        }  # fmt: skip
        unknown = set(changes) - set(args)
        if unknown:
            raise TypeError(f"unknown FlexibleJointArm parameters {sorted(unknown)}")
        args.update(changes)
        return type(self)(**args)

    def coordinate_names(self) -> list[str]:
        n = len(self.links)
        return [f"theta{i + 1}" for i in range(n)] + [f"motor{i + 1}" for i in range(n)]

    def actuated_joints(self) -> list[int]:
        """Every joint: each is driven by its motor through the spring."""
        return list(range(len(self.links)))

    def __repr__(self) -> str:
        return f"FlexibleJointArm(links={list(self.links)}, joints={list(self.joints)})"


__all__ = ["ElasticJoint", "FlexibleJointArm"]
