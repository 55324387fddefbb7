"""Shape normalisation of gains and references shared by the tracking laws (values are checked
by Rust)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array, require_finite
from ..references import Reference, as_reference
from ._base import NativeController


def gain(value: Any, name: str, n: int) -> np.ndarray:
    """A gain as given (scalar -> diagonal `(n,)`, `(n,)` diagonal, `(n, n)` matrix), flat."""
    arr = as_float_array(value, name)
    if np.ndim(value) == 0:
        arr = np.full(n, float(arr[0]))
    if arr.shape not in ((n,), (n, n)):
        raise ValueError(f"{name} must be a number, shape ({n},) or ({n}, {n}), got {arr.shape}")
    require_finite(arr, name)
    return np.ascontiguousarray(arr.reshape(-1))


def per_input(value: Any, name: str, n: int) -> np.ndarray:
    """A per-input gain: scalar (broadcast) or `(n,)`."""
    arr = as_float_array(value, name)
    if np.ndim(value) == 0:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have shape ({n},), got {arr.shape}")
    require_finite(arr, name)
    return arr


def real(value: Any, name: str) -> float:
    """`value` as a float; `TypeError` naming `name` if it is not a number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    return float(value)


def check_reference(reference: Reference, n: int, what: str) -> None:
    if reference.n != n:
        raise ValueError(f"reference has {reference.n} joints; the model needs {n} ({what})")


class Tracking(NativeController):
    """Shared constructor of the tracking controllers: a reference (or a set point) and gains."""

    def __init__(self, reference: Any, kp: Any, kd: Any) -> None:
        self.reference = as_reference(reference)
        self.kp = kp
        self.kd = kd


__all__ = ["Tracking", "check_reference", "gain", "per_input", "real"]
