"""Cross-section profiles that vary along a link.

A profile dimension is either a constant (float, m) or a vectorized callable `f(x)` of the
axial coordinate `x` in `[0, L]` (m) returning an array of the shape of `x` (m). Each
section gives the area `A(x)` (m^2) and the second moment of area `I(x)` (m^4) about the
neutral axis normal to the plane of motion (bending in the x-y plane of the arm).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Profile", "RectangularSection", "TubularSection", "evaluate_profile"]

#: A dimension that is constant (float) or varies along the link (vectorized callable of x, m).
Profile = float | Callable[[np.ndarray], np.ndarray]


def evaluate_profile(value: Profile, x: np.ndarray) -> np.ndarray:
    """Evaluate a constant or callable profile at the points `x` (any shape); float64 array."""
    x = np.asarray(x, dtype=float)
    out = np.asarray(value(x) if callable(value) else value, dtype=float)
    return np.broadcast_to(out, x.shape).copy()


@dataclass(frozen=True)
class RectangularSection:
    """Solid rectangle: width `b(x)` in the bending-neutral direction, thickness `t(x)` in the
    bending direction (m). `A = b t`, `I = b t^3 / 12`."""

    width: Profile
    thickness: Profile

    def area(self, x: np.ndarray) -> np.ndarray:
        """Cross-section area, m^2, shape of `x`."""
        return evaluate_profile(self.width, x) * evaluate_profile(self.thickness, x)

    def second_moment(self, x: np.ndarray) -> np.ndarray:
        """Second moment of area about the bending axis, m^4, shape of `x`."""
        return evaluate_profile(self.width, x) * evaluate_profile(self.thickness, x) ** 3 / 12.0


@dataclass(frozen=True)
class TubularSection:
    """Circular tube: outer diameter `D(x)` and wall thickness `w(x)` (m), `0 < w <= D/2`
    (`w = D/2` is a solid rod). `A = pi (D^2 - d^2) / 4`, `I = pi (D^4 - d^4) / 64`,
    `d = D - 2 w`."""

    outer_diameter: Profile
    wall_thickness: Profile

    def _diameters(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        big = evaluate_profile(self.outer_diameter, x)
        wall = evaluate_profile(self.wall_thickness, x)
        if np.any(wall > 0.5 * big + 1e-15):
            raise ValueError("wall thickness exceeds half the outer diameter")
        return big, np.maximum(big - 2.0 * wall, 0.0)

    def area(self, x: np.ndarray) -> np.ndarray:
        """Cross-section area, m^2, shape of `x`."""
        big, small = self._diameters(x)
        return np.pi * (big**2 - small**2) / 4.0

    def second_moment(self, x: np.ndarray) -> np.ndarray:
        """Second moment of area about a diameter, m^4, shape of `x`."""
        big, small = self._diameters(x)
        return np.pi * (big**4 - small**4) / 64.0
