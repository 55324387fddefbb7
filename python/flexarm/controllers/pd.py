"""Joint PD laws (`flexcore::control::pd`): `JointPD` (collocated, optional gravity
compensation) and `JointPDStrainFeedback` (a flexible link's joint PD plus tip-deflection
feedback, run as a native `StateFeedback`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _flexpy
from ..models import Model
from ._base import Controller
from ._gains import Tracking, actuated_joints, broadcast, joint_inertia, pd_gains, real
from .basic import StateFeedback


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


class JointPDStrainFeedback(Controller):
    """Joint PD with tip-deflection ("strain") feedback for a flexible link, to a set point:

    `u = kp (theta_r - theta) - kd theta' - ks d - ksd d'`, where `d = w(L) / L`, the tip
    deflection angle of the (first) flexible link (rad): the `tip_angle` output minus the
    joint angle. `d` is linear in the modal coordinates, so this is exactly the linear state
    feedback `u = -K (x - x_r)` with `K` read off the model's output Jacobians; it runs as a
    native `StateFeedback`. Gains: `kp` (N m/rad), `kd` (N m s/rad), `ks` (N m/rad), `ksd`
    (N m s/rad); `u_max` (N m) optional. A strain gauge at the root measures the curvature
    there, which for one dominant mode is proportional to `d`; on a hub-driven link a positive
    `ksd` damps the first mode.
    """

    def __init__(
        self,
        setpoint: float,
        kp: float,
        kd: float,
        ks: float = 0.0,
        ksd: float = 0.0,
        u_max: Any = None,
    ) -> None:
        self.setpoint = real(setpoint, "setpoint")
        self.gains = {
            "kp": real(kp, "kp"),
            "kd": real(kd, "kd"),
            "ks": real(ks, "ks"),
            "ksd": real(ksd, "ksd"),
        }
        for name, value in [("setpoint", self.setpoint), *self.gains.items()]:
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value} is invalid: expected a finite number")
        self.u_max = u_max

    def gain(self, model: Model) -> np.ndarray:
        """`K (1, nx)` on `model`."""
        if model.nu != 1 or model.n_joints != 1 or model.nq < 2:
            raise ValueError(
                "JointPDStrainFeedback needs a single actuated flexible link "
                f"(n_joints = nu = 1, nq >= 2); the model has n_joints = {model.n_joints}, "
                f"nu = {model.nu}, nq = {model.nq}"
            )
        nq, x0 = model.nq, np.zeros(model.nx)
        d = model.output_jacobian(x0, "tip_angle:0")[0] - model.output_jacobian(x0, "joint:0")[0]
        d_rate = np.zeros(model.nx)
        d_rate[nq:] = d[:nq]
        g = self.gains
        with np.errstate(over="ignore", invalid="ignore"):
            k = g["ks"] * d + g["ksd"] * d_rate
            k[0] += g["kp"]
            k[nq] += g["kd"]
        if not np.isfinite(k).all():
            raise ValueError(
                f"the gains {g} are too large: the state-feedback gain K overflows on this model"
            )
        return k[None, :]

    def build(self, model: Model) -> _flexpy.Controller:
        x_ref = np.zeros(model.nx)
        x_ref[0] = self.setpoint
        return StateFeedback(self.gain(model), x_ref=x_ref, u_max=self.u_max).build(model)


__all__ = ["JointPD", "JointPDStrainFeedback"]
