"""Angle wrapping, written once for the Python layer (the Rust core has its own one,
`flexcore::scalar::wrap_angle`, for the hot loops)."""

from __future__ import annotations

import numpy as np


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles (rad, any shape) wrapped into `[-pi, pi)`, elementwise."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


__all__ = ["wrap_angle"]
