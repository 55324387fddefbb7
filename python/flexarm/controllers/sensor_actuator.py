"""A quantizing sensor and a late actuator around any native controller
(`flexcore::control::sensor_actuator`): `SensorActuator(inner, quantization, input_delay)`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError, ParameterTypeError
from ..models import Model
from ._base import Controller, NativeController, native_inner


class SensorActuator(NativeController):
    """`inner` measuring state component `i` as `round(x_i / q_i) * q_i` and applying its input
    `input_delay` whole control periods after computing it (`u = 0` before).

    `quantization`: `{state index: step}` (steps in the component's unit, e.g. rad per encoder
    count) or an `(nx,)` array of steps (`0`: exact); `None` measures exactly. Around a
    `Disturbed` controller (`Disturbed(SensorActuator(inner), ...)`) measurement noise is
    quantized with the signal and input disturbances come after the delay."""

    kind = "sensor_actuator"

    def __init__(
        self,
        inner: Controller,
        quantization: Mapping[int, float] | Any = None,
        input_delay: int = 0,
    ) -> None:
        if not isinstance(inner, Controller):
            raise ParameterTypeError(
                f"inner must be a flexarm controller, got {type(inner).__name__}"
            )
        if isinstance(input_delay, bool) or not isinstance(input_delay, (int, np.integer)):
            raise ParameterTypeError(
                f"input_delay must be an integer (control periods), got "
                f"{type(input_delay).__name__}"
            )
        if isinstance(quantization, Mapping):
            for i, q in quantization.items():
                if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
                    raise ParameterError(
                        f"quantization key {i!r} is invalid: expected a state index >= 0"
                    )
                if not (np.isfinite(q) and q >= 0):
                    raise ParameterError(
                        f"quantization[{i}] = {q!r} is invalid: expected a finite step >= 0"
                    )
        self.inner = inner
        self.quantization = quantization
        self.input_delay = int(input_delay)
        self._check(input_delay=self.input_delay)

    def check_period(self, period: float) -> None:
        self.inner.check_period(period)

    def steps(self, nx: int) -> np.ndarray:
        """`(nx,)` quantization steps (0: exact)."""
        if self.quantization is None:
            return np.zeros(nx)
        if isinstance(self.quantization, Mapping):
            out = np.zeros(nx)
            for i, q in self.quantization.items():
                if i >= nx:
                    raise ParameterError(
                        f"quantization key {i} is invalid: expected a state index < nx = {nx}"
                    )
                out[i] = float(q)
            return out
        return np.asarray(self.quantization, dtype=np.float64)

    def native_params(self, model: Model) -> dict[str, Any]:
        msg = "SensorActuator needs a native inner controller (not a Callback)"
        return {
            "inner": native_inner(self.inner, model, msg),
            "quantization": self.steps(model.nx),
            "input_delay": self.input_delay,
        }


__all__ = ["SensorActuator"]
