"""The basic laws (`flexcore::control::basic`): `ZeroInput`, `OpenLoop`, `StateFeedback`, and
`Callback` (a Python callable, not native).

A controller object is independent of any model until `flexarm.rollout` calls its
`build(model)`, which returns the native controller. `Callback` wraps a Python callable
`(t, x (N, nx)) -> u (N, nu)` evaluated once per control period on the whole batch (for
prototyping; native controllers are much faster).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._validation import as_float_array
from ..models import Model
from ._base import Controller, NativeController


def wrap_flags(model: Model, wrap_angles: bool) -> list[bool]:
    """`(nx,)` flags marking the joint angles of `model` when `wrap_angles` (the native laws
    wrap those errors into [-pi, pi))."""
    return [bool(wrap_angles) and i < model.n_joints for i in range(model.nx)]


class ZeroInput(NativeController):
    """`u = 0`: passive motion."""

    kind = "zero_input"

    def native_params(self, model: Model) -> dict[str, Any]:
        return {"nx": model.nx, "nu": model.nu}


class OpenLoop(NativeController):
    """Prescribed inputs `u` of shape `(N, T, nu)` (one row per rollout), `(T, nu)` or `(T,)`
    (shared by all rollouts); `T` control periods, the last value held past the end (N m)."""

    kind = "open_loop"

    def __init__(self, u: Any) -> None:
        arr = as_float_array(u, "u")
        if arr.ndim == 1:
            arr = arr[None, :, None]
        elif arr.ndim == 2:
            arr = arr[None]
        self.u = np.ascontiguousarray(arr)
        # Rust checks the shape (N, T, nu), N, T >= 1, and the values (finite) now, nu when
        # the controller meets the model.
        self._check(u=self.u)

    def native_params(self, model: Model) -> dict[str, Any]:
        return {"nx": model.nx, "u": self.u}


class StateFeedback(NativeController):
    """`u = clamp(u_ff - K (x - x_ref), u_min, u_max)`.

    `K` `(nu, nx)` (a gain from `flexarm.lqr` or `control.place`), `x_ref` `(nx,)`, `u_ff`
    `(nu,)` (default 0), torque limits `u_max` (scalar or `(nu,)`, N m; `u_min` defaults to
    `-u_max`). `wrap_angles=True` wraps joint-angle errors into [-pi, pi), so the upright is
    reached from any winding of the joints.
    """

    kind = "state_feedback"

    def __init__(
        self,
        K: Any,
        x_ref: Any = None,
        u_ff: Any = None,
        u_max: Any = None,
        u_min: Any = None,
        wrap_angles: bool = False,
    ) -> None:
        k = as_float_array(K, "K")
        self.K = k[None, :] if k.ndim == 1 else k
        self.x_ref = None if x_ref is None else as_float_array(x_ref, "x_ref")
        self.u_ff = None if u_ff is None else as_float_array(u_ff, "u_ff").reshape(-1)
        self.u_max = u_max
        self.u_min = u_min
        self.wrap_angles = bool(wrap_angles)
        # Rust checks the ranks and values now, the sizes against the model when it meets one
        # (`state_feedback.K = shape (1, 4) is invalid: expected the model's (nu, nx) = (1, 8)`).
        given = {"K": self.K, "x_ref": self.x_ref, "u_ff": self.u_ff, "u_max": u_max,
                 "u_min": u_min}  # fmt: skip
        self._check(**{k: v for k, v in given.items() if v is not None})

    @classmethod
    def lqr(
        cls, model: Model, x_eq: Any, Q: Any, R: Any, *, tol: float = 1e-9, **kwargs: Any
    ) -> StateFeedback:
        """LQR balance at the equilibrium `x_eq (nx,)`: `K = flexarm.lqr(model, x_eq, Q, R)`
        on the exact linearization, `x_ref = x_eq`; other keyword arguments go to the
        constructor. `ValueError` if `x_eq` is not an equilibrium of the unforced model
        (`max |xdot| > tol`). The gain is the attribute `.K`."""
        from ..linear import lqr  # deferred: linear imports the models, as this package does

        x_eq = np.asarray(x_eq, dtype=np.float64)
        residual = equilibrium_residual(model, x_eq)
        if residual > tol:
            raise ValueError(f"x_eq is not an equilibrium of the model (|xdot| = {residual:.3g})")
        return cls(lqr(model, x_eq, Q, R), x_ref=x_eq, **kwargs)

    def native_params(self, model: Model) -> dict[str, Any]:
        nu, nx = model.nu, model.nx
        return {
            "K": self.K,
            "x_ref": np.zeros(nx) if self.x_ref is None else self.x_ref,
            "u_ff": np.zeros(nu) if self.u_ff is None else self.u_ff,
            "u_min": self.u_min,
            "u_max": self.u_max,
            "wrap": wrap_flags(model, self.wrap_angles),
        }


def equilibrium_residual(model: Model, x: Any) -> float:
    """`max |xdot|` of the unforced model at the state `x (nx,)`: 0 at an equilibrium."""
    return float(np.abs(model.forward_dynamics(x)).max())


class Callback(Controller):
    """A Python callable `fn(t, x) -> u` with `x (N, nx)` and `u (N, nu)`, called once per
    control period for the whole batch (the batch advances in lockstep)."""

    def __init__(self, fn: Callable[[float, np.ndarray], Any]) -> None:
        if not callable(fn):
            raise TypeError(f"Callback needs a callable, got {type(fn).__name__}")
        self.fn = fn

    def build(self, model: Model) -> Callable[[float, np.ndarray], Any]:
        return self.fn


__all__ = [
    "Callback",
    "Controller",
    "OpenLoop",
    "StateFeedback",
    "ZeroInput",
    "equilibrium_residual",
    "wrap_flags",
]
