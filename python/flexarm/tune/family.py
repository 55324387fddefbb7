"""A controller family: a parameter vector with bounds and a builder."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..controllers import Controller
from ..errors import ParameterError


@dataclasses.dataclass(frozen=True, eq=False)
class Family:
    """Controllers `build(p)` for parameter vectors `p (d,)` within `[lower, upper]`.

    `start (d,)`: the untuned parameters (the optimisers' starting point); `names (d,)`: what
    each entry is (with its unit, e.g. `"kp (N m/rad)"`). `ParameterError` for bounds with
    `lower > upper`, non-finite bounds, a start outside the bounds, or mismatched sizes."""

    name: str
    start: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    build: Callable[[np.ndarray], Controller]
    names: Sequence[str] = ()
    doc: str = ""

    def __post_init__(self) -> None:
        start = np.asarray(self.start, dtype=np.float64).reshape(-1)
        lower = np.asarray(self.lower, dtype=np.float64).reshape(-1)
        upper = np.asarray(self.upper, dtype=np.float64).reshape(-1)
        d = start.size
        if d == 0:
            raise ParameterError(f"family {self.name}: start is empty: expected >= 1 parameter")
        for what, arr in (("lower", lower), ("upper", upper)):
            if arr.size != d:
                raise ParameterError(
                    f"family {self.name}: {what} has {arr.size} entries; start has {d}"
                )
            if not np.isfinite(arr).all():
                i = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ParameterError(
                    f"family {self.name}: {what}[{i}] = {arr[i]} is invalid: "
                    "expected a finite bound"
                )
        bad = np.flatnonzero(lower > upper)
        if bad.size:
            i = int(bad[0])
            raise ParameterError(
                f"family {self.name}: bounds[{i}] = ({lower[i]}, {upper[i]}) is invalid: "
                "expected lower <= upper"
            )
        out = np.flatnonzero(~((lower <= start) & (start <= upper)))
        if out.size:
            i = int(out[0])
            raise ParameterError(
                f"family {self.name}: start[{i}] = {start[i]} is invalid: expected within "
                f"[{lower[i]}, {upper[i]}]"
            )
        names = list(self.names) or [f"p{i}" for i in range(d)]
        if len(names) != d:
            raise ParameterError(
                f"family {self.name}: names has {len(names)} entries; start has {d}"
            )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "names", tuple(names))

    @property
    def dim(self) -> int:
        return int(self.start.size)

    def to_unit(self, p: Any) -> np.ndarray:
        """Parameters mapped to the unit box `[0, 1]^d` (fixed entries, `lower = upper`, to 0)."""
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        return (np.asarray(p, dtype=np.float64) - self.lower) / span

    def from_unit(self, z: Any) -> np.ndarray:
        """The inverse of `to_unit`, clipped into the bounds."""
        z = np.clip(np.asarray(z, dtype=np.float64), 0.0, 1.0)
        return self.lower + z * (self.upper - self.lower)

    def describe(self, p: Any) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, np.asarray(p), strict=True)}


__all__ = ["Family"]
