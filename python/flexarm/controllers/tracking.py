"""Tracking of a precomputed trajectory (`flexcore::control::tracking`): `TrajectoryTracking`,
feedforward `u_ff(s)` plus state feedback `-K(s) (x - x_d(s))` along a stable inverse."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array, require_finite
from ..models import Model
from ._base import NativeController
from ._gains import input_limits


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
        x_d = as_float_array(x_d, "x_d")
        if x_d.ndim != 2:
            raise ValueError(f"x_d must have shape (n_samples, nx), got {x_d.shape}")
        u_ff = as_float_array(u_ff, "u_ff")
        if u_ff.ndim == 1:
            u_ff = u_ff[:, None]
        k = as_float_array(K, "K")
        if k.ndim == 1:
            k = k[None, :]
        for name, arr in (("x_d", x_d), ("u_ff", u_ff), ("K", k)):
            require_finite(arr, name)
        self.t_start = float(t_start)
        self.dt = float(dt)
        self.x_d = np.ascontiguousarray(x_d)
        self.u_ff = np.ascontiguousarray(u_ff)
        self.K = np.ascontiguousarray(k)
        self.u_max = u_max
        self.u_min = u_min
        self._check(t_start=self.t_start, dt=self.dt)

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
        nx, nu = model.nx, model.nu
        if self.x_d.shape[1] != nx:
            raise ValueError(f"x_d has {self.x_d.shape[1]} columns; the model has nx = {nx}")
        if self.u_ff.shape != (self.x_d.shape[0], nu):
            raise ValueError(
                f"u_ff has shape {self.u_ff.shape}; expected ({self.x_d.shape[0]}, {nu})"
            )
        u_min, u_max = input_limits(self.u_max, self.u_min, nu)
        return {
            "t_start": self.t_start, "dt": self.dt, "x_d": self.x_d, "u_ff": self.u_ff,
            "K": self.K, "u_max": u_max, "u_min": u_min,
        }  # fmt: skip


__all__ = ["TrajectoryTracking"]
