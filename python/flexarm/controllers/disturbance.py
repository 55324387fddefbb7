"""Disturbances for rollouts (`flexcore::control::disturbance`): `Disturbed(inner,
[Step(...), Pulse(...), Noise(...)], seed)` adds torque steps, pulses and band-limited noise
to the inputs of any native controller, to the state it measures, or as a generalized force
on any coordinate of `q` (a joint angle or a flexible link's modal coordinate), which the
rollout engine adds to the dynamics: `M qdd + h = B u + e_k d(t)`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError, ParameterTypeError
from ..models import Model
from ._base import Controller, NativeController, native_inner

_CHANNELS = {"input": 0, "measurement": 1, "coordinate": 2}


def _channel(channel: str) -> int:
    if channel not in _CHANNELS:
        raise ParameterError(
            f"channel = {channel!r} is invalid: expected 'input', 'measurement' or 'coordinate'"
        )
    return _CHANNELS[channel]


@dataclass(frozen=True)
class Step:
    """`amplitude` from rollout time `t_on` (s) on, at input `index` (N m); with
    `channel="measurement"`, on state component `index` as the controller measures it; with
    `channel="coordinate"`, a generalized force on coordinate `index` of `q` (N m on a joint
    angle; on a modal coordinate `delta_k` the force whose power is `amplitude * delta_k'`)."""

    t_on: float
    amplitude: float
    index: int = 0
    channel: str = "input"

    def row(self) -> list[float]:
        return [_channel(self.channel), self.index, self.t_on, self.amplitude]


@dataclass(frozen=True)
class Pulse:
    """`amplitude` on `[t_on, t_on + duration)` (s), at input, state or coordinate `index`."""

    t_on: float
    duration: float
    amplitude: float
    index: int = 0
    channel: str = "input"

    def row(self) -> list[float]:
        return [_channel(self.channel), self.index, self.t_on, self.duration, self.amplitude]


@dataclass(frozen=True)
class Noise:
    """Band-limited Gaussian noise: a first-order low-pass process of standard deviation
    `std` and corner frequency `bandwidth` (rad/s), sampled at the control times and held;
    each rollout of a batch gets its own realization from `(seed, rollout index)`."""

    std: float
    bandwidth: float
    index: int = 0
    channel: str = "input"

    def row(self) -> list[float]:
        return [_channel(self.channel), self.index, self.std, self.bandwidth]


class Disturbed(NativeController):
    """`inner` with `disturbances` (`Step`, `Pulse`, `Noise`) added to its output torque
    (channel `"input"`), to the state it measures (channel `"measurement"`) or to the
    dynamics as a generalized force on a coordinate (channel `"coordinate"`, held over each
    control period like the input; `fa.rollout` applies it, `fa.Simulator` refuses it, and
    it must be the outermost controller). The recorded input `u` includes the input
    disturbances, not the generalized forces. `seed` (with each rollout's index) fixes the
    noise, identical for any thread count; `rollout_offset` is added to the rollout index
    (the part of a split batch that starts at rollout `r` draws the whole batch's noise with
    `rollout_offset=r`)."""

    kind = "disturbed"

    def __init__(
        self,
        inner: Controller,
        disturbances: Sequence[Step | Pulse | Noise],
        seed: int = 0,
        rollout_offset: int = 0,
    ) -> None:
        if not isinstance(inner, Controller):
            raise ParameterTypeError(
                f"inner must be a flexarm controller, got {type(inner).__name__}"
            )
        self.inner = inner
        self.disturbances = list(disturbances)
        for d in self.disturbances:
            if not isinstance(d, (Step, Pulse, Noise)):
                raise ParameterTypeError(
                    f"disturbances must be Step, Pulse or Noise, got {type(d).__name__}"
                )
        self.seed = seed
        self.rollout_offset = rollout_offset
        self._check(seed=seed, rollout_offset=rollout_offset)

    def check_period(self, period: float) -> None:
        self.inner.check_period(period)

    def native_params(self, model: Model) -> dict[str, Any]:
        tables: dict[str, Any] = {}
        for name, cls, width in (("steps", Step, 4), ("pulses", Pulse, 5), ("noise", Noise, 4)):
            rows = [d.row() for d in self.disturbances if isinstance(d, cls)]
            if rows:
                tables[name] = np.asarray(rows, dtype=float).reshape(-1, width)
        msg = "Disturbed needs a native inner controller (not a Callback)"
        # Descriptions pickled before `rollout_offset` existed have none: 0.
        offset = getattr(self, "rollout_offset", 0)
        return {"inner": native_inner(self.inner, model, msg), "seed": self.seed,
                "rollout_offset": offset, **tables}  # fmt: skip


__all__ = ["Disturbed", "Noise", "Pulse", "Step"]
