"""Per-input PID (`flexcore::control::pid`): `PID`, one loop per input on a measured output,
with a derivative filter and conditional-integration anti-windup."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array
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
        # Rust checks the values now, the sizes against the model when it meets one.
        self._check(C=self.C, reference=self.reference, kp=kp, ki=ki, kd=kd, tf=tf,
                    C_rate=self.C_rate, u_ff=self.u_ff, u_max=u_max, u_min=u_min,
                    anti_windup=anti_windup)  # fmt: skip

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
        return {
            "C": self.C, "reference": self.reference, "kp": self.kp, "ki": self.ki,
            "kd": self.kd, "tf": self.tf, "C_rate": self.C_rate, "u_ff": self.u_ff,
            "u_max": self.u_max, "u_min": self.u_min, "anti_windup": self.anti_windup,
        }  # fmt: skip


__all__ = ["PID"]
