"""Tracking of a precomputed trajectory (`flexcore::control::tracking`): `TrajectoryTracking`,
feedforward `u_ff(s)` plus state feedback `-K(s) (x - x_d(s))` along a stable inverse."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array
from ..models import Model
from ._base import NativeController


class TrajectoryTracking(NativeController):
    """`u = clamp(u_ff(s) - K(s) (x - x_d(s)), u_min, u_max)` at trajectory time
    `s = t_start + t` (rollout time `t`, s).

    `x_d` `(n, nx)` desired states and `u_ff` `(n, nu)` (or `(n,)`) feedforward inputs (N m)
    sampled every `dt` (s) from `t_start` (s; e.g. `-T_pre` for a stable inverse that starts
    before the motion), interpolated linearly, end values held; `K` `(nu, nx)` constant or
    `(n, nu, nx)` time-varying (N m per state unit); torque limits `u_max` (scalar or `(nu,)`,
    `u_min` defaults to `-u_max`). `from_inversion` builds it from a `flexarm.inversion`
    result.
    """

    kind = "trajectory_tracking"

    def __init__(
        self,
        t_start: float,
        dt: float,
        x_d: Any,
        u_ff: Any,
        K: Any,
        u_max: Any = None,
        u_min: Any = None,
    ) -> None:
        u_ff = as_float_array(u_ff, "u_ff")
        k = as_float_array(K, "K")
        self.t_start = t_start
        self.dt = dt
        self.x_d = as_float_array(x_d, "x_d")
        self.u_ff = u_ff[:, None] if u_ff.ndim == 1 else u_ff
        self.K = k[None, :] if k.ndim == 1 else k
        self.u_max = u_max
        self.u_min = u_min
        # Rust checks the ranks and values now, the sizes against the model when it meets one.
        self._check(t_start=t_start, dt=dt, x_d=self.x_d, u_ff=self.u_ff, K=self.K,
                    u_max=u_max, u_min=u_min)  # fmt: skip

    @classmethod
    def from_inversion(
        cls, inversion: Any, K: Any, *, x_eq: Any = None, u_eq: float = 0.0, **kwargs: Any
    ) -> TrajectoryTracking:
        """From a `flexarm.inversion` result (deviation coordinates about `x_eq`, `u_eq`; rest
        at zero by default): `x_d = x_eq + inversion.x`, `u_ff = u_eq + inversion.u`,
        `t_start = inversion.t[0]`. Other keyword arguments (`u_max`, `u_min`) go to the
        constructor."""
        x = np.asarray(inversion.x, dtype=float)
        x_eq = np.zeros(x.shape[1]) if x_eq is None else np.asarray(x_eq, dtype=float)
        u = np.asarray(inversion.u, dtype=float).reshape(len(inversion.t), -1)
        return cls(float(inversion.t[0]), float(inversion.t[1] - inversion.t[0]),
                   x + x_eq[None, :], u + u_eq, K, **kwargs)  # fmt: skip

    def native_params(self, model: Model) -> dict[str, Any]:
        return {
            "t_start": self.t_start, "dt": self.dt, "x_d": self.x_d, "u_ff": self.u_ff,
            "K": self.K, "u_max": self.u_max, "u_min": self.u_min,
        }  # fmt: skip


__all__ = ["TrajectoryTracking"]
