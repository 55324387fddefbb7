"""The controller base classes: `Controller` (anything `flexarm.rollout` runs) and
`NativeController` (a kind of the native registry, `flexcore::control::KINDS`)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .. import _flexpy
from ..models import Model


class Controller:
    """Base class: `build(model)` returns the native controller (or a callable)."""

    def build(self, model: Model) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def check_period(self, period: float) -> None:
        """Checks that the controller can run with control period `period` (s, `control_every
        * dt` of the rollout); `ValueError` if not. Most laws work at any period."""

    def __repr__(self) -> str:
        """The class, its registry kind and its parameters (small arrays in full, large ones
        by shape): `StateFeedback [state_feedback](K=[[-1603.6, ...]], ...)`."""
        kind = getattr(self, "kind", None)
        head = type(self).__name__ + (f" [{kind}]" if isinstance(kind, str) else "")
        parts = [f"{k}={_short(v)}" for k, v in vars(self).items() if not k.startswith("_")]
        return f"{head}({', '.join(parts)})"


class NativeController(Controller):
    """A controller kind of the native registry: the class states its `kind` and turns its
    arguments into the kind's parameters (`native_params(model)`); Rust validates them (types,
    choices and bounds when the object is made, sizes when it is built for a model) and builds
    the law. `schema()` is the kind's description: name, doc, and each parameter's unit, doc,
    type, default and bound."""

    kind: ClassVar[str]

    def _check(self, **given: Any) -> None:
        """Rust's checks of the values known before a model is (names, types, bounds)."""
        _flexpy.check_controller_params(self.kind, given)

    def native_params(self, model: Model) -> dict[str, Any]:  # pragma: no cover - abstract
        """The kind's parameters for `model`, as `controller_schema(kind)` names them."""
        raise NotImplementedError

    def build(self, model: Model) -> _flexpy.Controller:
        return _flexpy.build_controller(self.kind, self.native_params(model), model.native)

    # Pickling (to run on a Dask worker): a controller is a plain Python description (its
    # arguments; nested controllers and references pickle themselves) and the native law is
    # built per model on the worker. A law built once without a model (`_native`, e.g.
    # `FlexibleJointBackstepping`) is rebuilt from the kind and its parameters.
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        if isinstance(state.get("_native"), _flexpy.Controller):
            del state["_native"]
            state["_rebuild_native"] = True
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        rebuild = state.pop("_rebuild_native", False)
        self.__dict__.update(state)
        if rebuild:
            self._native = _flexpy.build_controller(self.kind, self.native_params(None))

    @classmethod
    def schema(cls) -> dict[str, Any]:
        """The native description of this kind (`flexarm._flexpy.controller_schema`)."""
        return _flexpy.controller_schema(cls.kind)


def native_inner(ctrl: Controller, model: Model, message: str) -> _flexpy.Controller:
    """`ctrl` built for `model`; `TypeError(message)` if it is not native (a `Callback`)."""
    inner = ctrl.build(model)
    if not isinstance(inner, _flexpy.Controller):
        raise TypeError(message)
    return inner


__all__ = ["Controller", "NativeController", "native_inner"]


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= 12:
            return np.array2string(value, precision=5, separator=", ").replace("\n", "")
        return f"array{value.shape}"
    if callable(value) and not isinstance(value, Controller):
        return getattr(value, "__name__", type(value).__name__)
    return repr(value)
