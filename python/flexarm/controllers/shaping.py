"""Input shaping (`flexcore::control::shaping`): `ZVShaper`, `ZVDShaper` (zero-vibration
shapers for a mode, Singer & Seering 1990); shape a reference with `reference.shaped(shaper)`.
The `Shaper` class lives in `flexarm.references`."""

from __future__ import annotations

from ..references import Shaper


def ZVShaper(omega_n: float, zeta: float = 0.0) -> Shaper:  # noqa: N802 - a class-like factory
    """`Shaper.zv(omega_n, zeta)`: zero-vibration shaper for a mode (rad/s, damping ratio)."""
    return Shaper.zv(omega_n, zeta)


def ZVDShaper(omega_n: float, zeta: float = 0.0) -> Shaper:  # noqa: N802
    """`Shaper.zvd(omega_n, zeta)`: zero-vibration-derivative shaper."""
    return Shaper.zvd(omega_n, zeta)


__all__ = ["Shaper", "ZVDShaper", "ZVShaper"]
