"""Argument checks shared by the public API: every failure names the argument and the value."""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np


def as_float_array(value: object, name: str, ndim: int | None = None) -> np.ndarray:
    """`value` as a C-contiguous float64 array (a scalar becomes shape `(1,)`, as with
    `np.ascontiguousarray`); `TypeError` naming `name` if it is not real numbers: `None`
    (numpy would make it NaN) and complex values (numpy would keep only the real part) are
    refused, not converted."""
    if value is None:
        raise TypeError(f"{name} must be an array of real numbers, got None")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc
    if raw.dtype.kind == "c":
        raise TypeError(
            f"{name} must be an array of real numbers, got complex values (dtype {raw.dtype}); "
            "pass the real part explicitly"
        )
    if raw.dtype.kind == "O" and any(v is None or isinstance(v, complex) for v in raw.flat):
        raise TypeError(f"{name} must be an array of real numbers, got None or complex entries")
    try:
        arr = np.ascontiguousarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    return arr


def require_finite(arr: np.ndarray, name: str) -> None:
    """`ValueError` naming the first non-finite entry of `arr`."""
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name}{list(index)} = {arr[index]} is not finite")


def positive_float(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} = {value!r} is invalid: expected a finite number > 0")
    return v


def positive_int(value: object, name: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    v = int(value)
    if v < minimum:
        raise ValueError(f"{name} = {v} is invalid: expected an integer >= {minimum}")
    return v


def vector(value: object, name: str, length: int) -> np.ndarray:
    """A finite 1-D float vector of the given length."""
    arr = as_float_array(value, name)
    if arr.ndim == 0 and length == 1:
        arr = arr.reshape(1)
    if arr.shape != (length,):
        raise ValueError(f"{name} must have shape ({length},), got {arr.shape}")
    require_finite(arr, name)
    return arr


def is_sequence_of(value: object, kind: type) -> bool:
    return (
        isinstance(value, Sequence) and len(value) > 0 and all(isinstance(v, kind) for v in value)
    )
