"""Combinators (`flexcore::control::combinators`): `Saturated` (limits on any native
controller) and `Switching` (latched hand-over in a region: `ball`, `quadratic`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _flexpy
from .._validation import as_float_array, broadcast_bounds
from ..models import Model
from ._base import Controller, NativeController, native_inner
from ._gains import real
from .basic import wrap_flags


class Saturated(NativeController):
    """`u = clamp(inner(x), u_min, u_max)` elementwise (N m; `u_min` defaults to `-u_max`)."""

    kind = "saturated"

    def check_period(self, period: float) -> None:
        self.inner.check_period(period)

    def __init__(self, inner: Controller, u_max: Any, u_min: Any = None) -> None:
        if not isinstance(inner, Controller):
            raise TypeError(f"inner must be a flexarm controller, got {type(inner).__name__}")
        self.inner = inner
        self.u_max = u_max
        self.u_min = u_min

    @classmethod
    def limit(cls, inner: Controller, u_max: Any, nu: int) -> Controller:
        """`inner` limited to `|u| <= u_max` (N m, a number broadcast to the `nu` inputs or a
        list of `nu`), or `inner` itself when `u_max` is `None`."""
        if u_max is None:
            return inner
        return cls(inner, u_max if isinstance(u_max, list) else [float(u_max)] * nu)

    def native_params(self, model: Model) -> dict[str, Any]:
        nu = model.nu
        u_max = broadcast_bounds(self.u_max, "u_max", nu, np.inf)
        u_min = (
            [-v for v in u_max]
            if self.u_min is None
            else broadcast_bounds(self.u_min, "u_min", nu, -np.inf)
        )
        msg = "Saturated needs a native inner controller (not a Callback)"
        return {"inner": native_inner(self.inner, model, msg), "u_min": u_min, "u_max": u_max}


class SwitchCondition:
    """A region of the state space where `Switching` hands over (see `ball`, `quadratic`).

    `wrap_angles=True` wraps the joint-angle errors to [-pi, pi) (the model decides which
    components are joint angles)."""

    def __init__(
        self,
        kind: str,
        center: Any,
        *,
        scale: Any = None,
        P: Any = None,
        level: float = 1.0,
        wrap_angles: bool = True,
    ) -> None:
        if kind not in ("ball", "quadratic"):
            raise ValueError(f"kind = {kind!r} is invalid: expected 'ball' or 'quadratic'")
        if kind == "quadratic" and P is None:
            # Found by tests/test_reliability_controllers.py: P=None used to reach an
            # `assert` in build() (an AssertionError, not a documented error).
            raise TypeError("P must be an (nx, nx) array for a quadratic region, got None")
        self.kind = kind
        self.center = as_float_array(center, "center", ndim=1)
        self.scale = None if scale is None else as_float_array(scale, "scale").reshape(-1)
        self.P = None if P is None else as_float_array(P, "P")
        self.level = real(level, "level")
        self.wrap_angles = bool(wrap_angles)

    def build(self, model: Model) -> _flexpy.SwitchCondition:
        nx = model.nx
        if self.center.shape != (nx,):
            raise ValueError(f"center must have shape ({nx},), got {self.center.shape}")
        wrap = wrap_flags(model, self.wrap_angles)
        if self.kind == "ball":
            scale = self.scale * np.ones(nx) if self.scale is not None else np.ones(nx)
            return _flexpy.SwitchCondition.ball(self.center, scale, wrap)
        assert self.P is not None
        if self.P.shape != (nx, nx):
            raise ValueError(f"P must have shape ({nx}, {nx}), got {self.P.shape}")
        return _flexpy.SwitchCondition.quadratic(self.center, self.P, wrap, self.level)

    def holds(self, model: Model, x: Any) -> Any:
        """Whether `x (nx,)` or each row of `x (N, nx)` is inside the region."""
        return self.build(model).holds(as_float_array(x, "x"))


def ball(center: Any, scale: Any, wrap_angles: bool = True) -> SwitchCondition:
    """`sum_i ((x_i - center_i) / scale_i)^2 <= 1` (scale in the units of `x_i`, `inf` to
    ignore a component)."""
    return SwitchCondition("ball", center, scale=scale, wrap_angles=wrap_angles)


def quadratic(center: Any, P: Any, level: float, wrap_angles: bool = True) -> SwitchCondition:
    """`(x - center)' P (x - center) <= level`, e.g. a sublevel set of an LQR cost-to-go."""
    return SwitchCondition("quadratic", center, P=P, level=level, wrap_angles=wrap_angles)


class Switching(NativeController):
    """`first` until the state enters `condition`, then `second` for the rest of the rollout
    (latched; `second` is reset with the state at the switch)."""

    kind = "switching"

    def __init__(self, first: Controller, second: Controller, condition: SwitchCondition) -> None:
        for name, c in (("first", first), ("second", second)):
            if not isinstance(c, Controller):
                raise TypeError(f"{name} must be a flexarm controller, got {type(c).__name__}")
        if not isinstance(condition, SwitchCondition):
            raise TypeError(
                f"condition must be a SwitchCondition (fa.controllers.ball / quadratic), "
                f"got {type(condition).__name__}"
            )
        self.first = first
        self.second = second
        self.condition = condition

    def check_period(self, period: float) -> None:
        self.first.check_period(period)
        self.second.check_period(period)

    def native_params(self, model: Model) -> dict[str, Any]:
        msg = "Switching needs native controllers (not Callback)"
        return {
            "first": native_inner(self.first, model, msg),
            "second": native_inner(self.second, model, msg),
            "condition": self.condition.build(model),
        }


__all__ = ["Saturated", "SwitchCondition", "Switching", "ball", "quadratic"]
