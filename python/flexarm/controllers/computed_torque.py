"""The seed's computed torque on the rigid model (`flexcore::control::computed_torque`)."""

from __future__ import annotations

from typing import Any

from ..models import Model
from ._gains import Tracking, broadcast, pd_gains


class ComputedTorque(Tracking):
    """The seed's computed torque on the rigid model (modal coordinates and rates set to 0):

    `u = M11(q, 0) (qdd_r + Kd (qd_r - qd) + Kp (q_r - q)) + f1(q, qd) + h1(q, 0)`.

    On a fully actuated rigid arm the error `e = q_r - q` obeys `e'' + Kd e' + Kp e = 0`
    (exactly in continuous time; the zero-order hold adds an error of about `0.3 dt` per unit
    of the tracking torque's rate, first order in `dt`). On a flexible arm it is the rigid
    design, blind to the modes (control spillover). `reference` over all joints; `kp`
    (1/s^2), `kd` (1/s): scalar, diagonal `(n,)` or `(n, n)`. Needs every joint actuated.
    """

    kind = "computed_torque"

    @classmethod
    def from_natural_frequency(
        cls, model: Model, reference: Any, natural_frequency: Any, damping_ratio: float = 1.0
    ) -> ComputedTorque:
        """Outer-loop gains from a closed-loop natural frequency `w` (rad/s, a number or one
        per loop) and damping ratio `z`: `kp = w^2` (1/s^2), `kd = 2 z w` (1/s), one loop per
        joint (`model.n_joints` loops)."""
        kp, kd = pd_gains(natural_frequency, damping_ratio, model.n_joints)
        return cls(reference, kp, kd)

    def native_params(self, model: Model) -> dict[str, Any]:
        # Rust refuses an underactuated model (`model = 1 of 2 joints actuated is invalid:
        # expected every joint actuated`) and a reference of the wrong size.
        n = model.n_joints
        return {
            "reference": self.reference.native,
            "kp": broadcast(self.kp, n),
            "kd": broadcast(self.kd, n),
        }


__all__ = ["ComputedTorque"]
