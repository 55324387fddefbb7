"""Combinators (`flexcore::control::combinators`): `Saturated` (limits on any native
controller) and `Switching` (latched hand-over in a region: `ball`, `quadratic`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _flexpy
from .._validation import as_float_array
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
        msg = "Saturated needs a native inner controller (not a Callback)"
        inner = native_inner(self.inner, model, msg)
        return {"inner": inner, "u_min": self.u_min, "u_max": self.u_max}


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
        # Rust checks the sizes against the model (`wrap` has one flag per model state).
        nx = model.nx
        wrap = wrap_flags(model, self.wrap_angles)
        if self.kind == "ball":
            scale = self.scale * np.ones(nx) if self.scale is not None else np.ones(nx)
            return _flexpy.SwitchCondition.ball(self.center, scale, wrap)
        assert self.P is not None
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
    """`first` until the state enters `condition`, then `second`.

    Latched (`leave=None`): `second` for the rest of the rollout. Recoverable (`leave` a
    larger `SwitchCondition` containing `condition`): the regions are checked at every control
    call; when the state is outside `leave` while `second` runs, `first` takes over again and
    `second` takes over the next time the state enters `condition` (hysteresis between the two
    boundaries). Each law is reset with the state at its switch.

    With a `Callback` as `first` or `second` the switching runs in Python (see
    `_PythonSwitching`): the native leg is then evaluated from a fresh instance at every call
    (right for memoryless laws such as state feedback or the energy swing-up, not for laws
    with internal state such as observers or integrators)."""

    kind = "switching"

    def __init__(
        self,
        first: Controller,
        second: Controller,
        condition: SwitchCondition,
        leave: SwitchCondition | None = None,
    ) -> None:
        for name, c in (("first", first), ("second", second)):
            if not isinstance(c, Controller):
                raise TypeError(f"{name} must be a flexarm controller, got {type(c).__name__}")
        if not isinstance(condition, SwitchCondition):
            raise TypeError(
                f"condition must be a SwitchCondition (fa.controllers.ball / quadratic), "
                f"got {type(condition).__name__}"
            )
        if leave is not None and not isinstance(leave, SwitchCondition):
            raise TypeError(
                f"leave must be a SwitchCondition (fa.controllers.ball / quadratic) or None, "
                f"got {type(leave).__name__}"
            )
        self.first = first
        self.second = second
        self.condition = condition
        self.leave = leave

    def check_period(self, period: float) -> None:
        self.first.check_period(period)
        self.second.check_period(period)

    def build(self, model: Model) -> Any:
        first, second = self.first.build(model), self.second.build(model)
        if isinstance(first, _flexpy.Controller) and isinstance(second, _flexpy.Controller):
            return _flexpy.build_controller(
                self.kind, self._params(model, first, second), model.native
            )
        leave = None if self.leave is None else self.leave.build(model)
        return _PythonSwitching(first, second, self.condition.build(model), leave)

    def _params(self, model: Model, first: Any, second: Any) -> dict[str, Any]:
        params = {"first": first, "second": second, "condition": self.condition.build(model)}
        if self.leave is not None:
            params["leave"] = self.leave.build(model)
        return params

    def native_params(self, model: Model) -> dict[str, Any]:
        msg = "Switching needs native controllers here (a Callback leg runs in Python: build)"
        return self._params(
            model,
            native_inner(self.first, model, msg),
            native_inner(self.second, model, msg),
        )


class _PythonSwitching:
    """The `Switching` logic over a batch in lockstep, for a `Callback` leg: a callable
    `(t, x (N, nx)) -> u (N, nu)` keeping one flag per rollout (made at the first call, so one
    object per rollout: `Switching.build` makes a new one each time)."""

    def __init__(self, first: Any, second: Any, condition: Any, leave: Any) -> None:
        self.legs = (first, second)
        self.condition = condition
        self.leave = leave
        self.switched: np.ndarray | None = None

    @staticmethod
    def _call(leg: Any, t: float, x: np.ndarray) -> np.ndarray:
        u = leg.control(t, x) if isinstance(leg, _flexpy.Controller) else leg(t, x)
        return np.asarray(u, dtype=np.float64).reshape(x.shape[0], -1)

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self.switched is None or self.switched.shape != (x.shape[0],):
            self.switched = np.zeros(x.shape[0], dtype=bool)
        # As the native instance: a law that hands back does not re-check `condition` in
        # the same call.
        was_on = self.switched
        on = ~was_on & np.asarray(self.condition.holds(x), dtype=bool)
        if self.leave is None:
            on |= was_on
        elif was_on.any():
            on |= was_on & np.asarray(self.leave.holds(x), dtype=bool)
        self.switched = on
        parts = {}
        for flag, leg in zip((False, True), self.legs, strict=True):
            rows = np.flatnonzero(on == flag)
            if rows.size:
                parts[flag] = (rows, self._call(leg, t, x[rows]))
        nu = next(iter(parts.values()))[1].shape[1]
        u = np.empty((x.shape[0], nu))
        for rows, values in parts.values():
            u[rows] = values
        return u


__all__ = ["Saturated", "SwitchCondition", "Switching", "ball", "quadratic"]
