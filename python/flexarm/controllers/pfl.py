"""Partial feedback linearization (`flexcore::control::pfl`, Spong 1994): `CollocatedPFL`
and `NonCollocatedPFL`, each with an outer PD loop."""

from __future__ import annotations

from typing import Any

from ..models import Model
from ._gains import Tracking, broadcast, pd_gains


class CollocatedPFL(Tracking):
    """Collocated partial feedback linearization (Spong 1994) with an outer PD loop.

    `tau = Mbar v + hbar` with `Mbar = M_aa - M_ap M_pp^-1 M_pa`, `hbar = h_a - M_ap M_pp^-1
    h_p` imposes `qdd_a = v` on the actuated joints exactly, `v = qdd_r + Kd (qd_r - qd_a) +
    Kp (q_r - q_a)`. This is the torque the seed's "dynamic compensation" `-M^-1 (C qd + G)`
    (an acceleration, docs/design.md slip 4) should have been. Any joint-torque model; the passive
    coordinates (unactuated joints, modes) follow their own dynamics.
    """

    kind = "collocated_pfl"

    @classmethod
    def from_natural_frequency(
        cls, model: Model, reference: Any, natural_frequency: Any, damping_ratio: float = 1.0
    ) -> CollocatedPFL:
        """Outer-loop gains from a closed-loop natural frequency `w` (rad/s, a number or one
        per loop) and damping ratio `z`: `kp = w^2` (1/s^2), `kd = 2 z w` (1/s), one loop per
        actuated joint (`model.nu` loops)."""
        kp, kd = pd_gains(natural_frequency, damping_ratio, model.nu)
        return cls(reference, kp, kd)

    def native_params(self, model: Model) -> dict[str, Any]:
        n = model.nu
        return {
            "reference": self.reference.native,
            "kp": broadcast(self.kp, n),
            "kd": broadcast(self.kd, n),
        }


class NonCollocatedPFL(Tracking):
    """Non-collocated PFL (Spong 1994): imposes `qdd_p = v_p` on the passive coordinates
    (as many as inputs; the Acrobot's shoulder), `v_p = qdd_r + Kd (qd_r - qd_p) + Kp (q_r -
    q_p)`, by solving the passive rows for the actuated acceleration; needs `M_pa` invertible.

    Where `|det M_pa| < det_min` (kg m^2 for a two-link arm), `singular="zero"` outputs 0 for
    that period, `singular="nan"` stops the rollout (`non_finite`). Holding the Acrobot's
    `theta1` leaves link 2 to the zero dynamics of the output `theta1`: for the seed's arm
    `12 th2'' = 80 th2` about the upright (docs/design.md slip 2), rate `sqrt(80/12) = 2.582 /s`.
    """

    kind = "non_collocated_pfl"

    def __init__(
        self,
        reference: Any,
        kp: Any,
        kd: Any,
        det_min: float = 1e-9,
        singular: str = "zero",
    ) -> None:
        super().__init__(reference, kp, kd)
        self._check(det_min=det_min, singular=singular)
        self.det_min = float(det_min)
        self.singular = singular

    def native_params(self, model: Model) -> dict[str, Any]:
        n = model.nu
        return {
            "reference": self.reference.native,
            "kp": broadcast(self.kp, n),
            "kd": broadcast(self.kd, n),
            "det_min": self.det_min,
            "singular": self.singular,
        }


__all__ = ["CollocatedPFL", "NonCollocatedPFL"]
