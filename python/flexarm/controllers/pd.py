"""Joint PD laws (`flexcore::control::pd`): `JointPD` (collocated, optional gravity
compensation) and `JointPDStrainFeedback` (a flexible link's joint PD plus tip-deflection
feedback, designed in Rust and run as a native state feedback)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..models import Model
from ._base import NativeController
from ._gains import Tracking, actuated_joints, broadcast, joint_inertia, pd_gains


class JointPD(Tracking):
    """Collocated joint PD, `u_k = Kp_k (q_r,k - q_a(k)) + Kd_k (qd_r,k - qd_a(k))
    [+ h(q, 0)_a(k)]`, one loop per input `k` on the joint `a(k)` it drives.

    `reference` over the `nu` actuated joints (in input order), or a set point; `kp`
    (N m/rad) and `kd` (N m s/rad) scalars or `(nu,)`, `>= 0`. `gravity_compensation=True`
    adds the model's bias at zero velocity on the actuated joints (gravity).
    """

    kind = "joint_pd"

    def __init__(
        self, reference: Any, kp: Any, kd: Any, gravity_compensation: bool = False
    ) -> None:
        super().__init__(reference, kp, kd)
        self.gravity_compensation = bool(gravity_compensation)

    @classmethod
    def from_natural_frequency(
        cls,
        model: Model,
        reference: Any,
        natural_frequency: Any,
        damping_ratio: float = 1.0,
        *,
        q: Any = None,
        gravity_compensation: bool = False,
    ) -> JointPD:
        """Gains from a closed-loop natural frequency `w` (rad/s, a number or `(nu,)`) and
        damping ratio `z`: `kp = J w^2` (N m/rad), `kd = 2 z w J` (N m s/rad), `J` the
        diagonal entry of the mass matrix at `q` (`(nq,)` or a state `(nx,)`; default rest)
        for the joint each input drives (`actuated_joints`)."""
        joints = actuated_joints(model)
        q = np.zeros(model.nq) if q is None else q
        kp, kd = pd_gains(
            natural_frequency, damping_ratio, len(joints), joint_inertia(model, q, joints)
        )
        return cls(reference, kp, kd, gravity_compensation=gravity_compensation)

    def native_params(self, model: Model) -> dict[str, Any]:
        return {
            "reference": self.reference.native,
            "kp": broadcast(self.kp, model.nu),
            "kd": broadcast(self.kd, model.nu),
            "gravity_compensation": self.gravity_compensation,
        }


class JointPDStrainFeedback(NativeController):
    """Joint PD with tip-deflection ("strain") feedback for a flexible link, to a set point:

    `u = kp (theta_r - theta) - kd theta' - ks d - ksd d'`, where `d = w(L) / L`, the tip
    deflection angle of the (first) flexible link (rad): the `tip_angle` output minus the
    joint angle. `d` is linear in the modal coordinates, so this is exactly the linear state
    feedback `u = -K (x - x_r)` with `K` read off the model's output Jacobians (designed in
    Rust, `flexcore::control::pd::strain_feedback_gain`); it runs as a native state feedback.
    Gains: `kp` (N m/rad), `kd` (N m s/rad), `ks` (N m/rad), `ksd` (N m s/rad), finite
    numbers; `setpoint` (rad); `u_max` (N m, a number or `(1,)`) optional. A strain gauge at
    the root measures the curvature there, which for one dominant mode is proportional to `d`;
    on a hub-driven link a positive `ksd` damps the first mode.
    """

    kind = "joint_pd_strain_feedback"

    def __init__(
        self,
        setpoint: float,
        kp: float,
        kd: float,
        ks: float = 0.0,
        ksd: float = 0.0,
        u_max: Any = None,
    ) -> None:
        self.setpoint = setpoint
        self.gains = {"kp": kp, "kd": kd, "ks": ks, "ksd": ksd}
        self.u_max = u_max
        self._check(setpoint=setpoint, **self.gains)

    def native_params(self, model: Model) -> dict[str, Any]:
        return {"setpoint": self.setpoint, **self.gains, "u_max": self.u_max}

    def gain(self, model: Model) -> np.ndarray:
        """`K (1, nx)` on `model`."""
        return self.build(model).gain


__all__ = ["JointPD", "JointPDStrainFeedback"]
