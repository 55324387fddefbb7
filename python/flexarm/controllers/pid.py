"""Per-input PID (`flexcore::control::pid`): `PID`, one loop per input on a measured output,
with a derivative filter and conditional-integration anti-windup."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array, broadcast_bounds, require_finite
from ..models import Model
from ._base import NativeController


class PID(NativeController):
    """`u_i = clamp(u_ff_i + kp_i e_i + ki_i z_i - kd_i d_i, u_min_i, u_max_i)` per input `i`.

    `C` `(nu, nx)` the measured outputs, one per input (e.g. the actuated joint angles:
    `PID.on_joints`), `reference` (scalar or `(nu,)`, output units) their set point,
    `e = reference - C x`, `z` the integral of `e` on the control grid (output units times
    s), `d` the rate of `C x`: `C_rate x` when `C_rate` `(nu, nx)` is given (measured rates,
    unfiltered), else `C x` differentiated through `s / (tf s + 1)` (`tf`, s; `0` the plain
    backward difference). The derivative acts on the measurement, so a set-point step gives
    no kick. Gains `kp` (N m per output unit), `ki` (N m per output unit and s), `kd` (N m s
    per output unit), scalars or `(nu,)`, all `>= 0`; `u_ff` `(nu,)` (N m); torque limits
    `u_max` (`u_min` defaults to `-u_max`). With `anti_windup="clamp"` an input's integrator
    stops while its update would push that saturated input further out.
    """

    kind = "pid"

    def __init__(
        self,
        C: Any,
        reference: Any,
        kp: Any = 0.0,
        ki: Any = 0.0,
        kd: Any = 0.0,
        tf: Any = 0.0,
        C_rate: Any = None,
        u_ff: Any = None,
        u_max: Any = None,
        u_min: Any = None,
        anti_windup: str = "clamp",
    ) -> None:
        self.C = np.atleast_2d(as_float_array(C, "C"))
        self.C_rate = None if C_rate is None else np.atleast_2d(as_float_array(C_rate, "C_rate"))
        self.reference = as_float_array(reference, "reference")
        self.u_ff = None if u_ff is None else as_float_array(u_ff, "u_ff").reshape(-1)
        self.kp, self.ki, self.kd, self.tf = kp, ki, kd, tf
        self.u_max = u_max
        self.u_min = u_min
        self.anti_windup = anti_windup
        for name in ("C", "reference"):
            require_finite(getattr(self, name), name)
        self._check(kp=kp, ki=ki, kd=kd, tf=tf, anti_windup=anti_windup)

    @classmethod
    def on_joints(cls, model: Model, reference: Any, **kwargs: Any) -> PID:
        """PID on the actuated joint angles of `model` (rad), the derivative read from the
        joint velocities (`C_rate`); keyword arguments go to the constructor."""
        act = model.actuated_joints()
        nq = model.nq
        C = np.zeros((len(act), model.nx))
        C_rate = np.zeros_like(C)
        for row, j in enumerate(act):
            C[row, j] = 1.0
            C_rate[row, nq + j] = 1.0
        return cls(C, reference, C_rate=C_rate, **kwargs)

    def native_params(self, model: Model) -> dict[str, Any]:
        nu, nx = model.nu, model.nx
        if self.C.shape != (nu, nx):
            raise ValueError(f"C has shape {self.C.shape}; the model needs ({nu}, {nx})")
        u_max = broadcast_bounds(self.u_max, "u_max", nu, np.inf)
        u_min = (
            [-v for v in u_max]
            if self.u_min is None
            else broadcast_bounds(self.u_min, "u_min", nu, -np.inf)
        )
        return {
            "C": self.C, "reference": self.reference, "kp": self.kp, "ki": self.ki,
            "kd": self.kd, "tf": self.tf, "C_rate": self.C_rate, "u_ff": self.u_ff,
            "u_max": u_max, "u_min": u_min, "anti_windup": self.anti_windup,
        }  # fmt: skip


__all__ = ["PID"]
