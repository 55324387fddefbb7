"""Modal descriptions of flexible links (mirrors `flexcore::beam`): `modal_parts` and the
normalisers of beam parameters shared by the flexible models."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import _flexpy
from .base import _listed

BOUNDARIES = ("clamped_free", "clamped_mass")


def _is_real(value: Any) -> bool:
    return isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)


def _damping(value: Any) -> Any:
    """A damping ratio as the builder reads it: a number as it is, a sequence as a list (Rust
    checks the types and values, naming `damping_ratio`)."""
    return _listed(value)


def _beam(
    length: Any, linear_density: Any, flexural_rigidity: Any, modes: Any, boundary: Any, zeta: Any
) -> dict[str, Any]:
    return {
        "length": length,
        "linear_density": linear_density,
        "flexural_rigidity": flexural_rigidity,
        "n_modes": modes,
        "boundary": boundary,
        "damping_ratio": _damping(zeta),
    }


def modal_parts(
    length: float,
    linear_density: float,
    flexural_rigidity: float,
    modes: int,
    *,
    boundary: str = "clamped_free",
    damping_ratio: float | Sequence[float] = 0.0,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
) -> dict[str, Any]:
    """The explicit modal description (`ModalParts` fields: floats and numpy arrays) of a
    uniform link, e.g. as a template for a finite-element one. Shapes are dimensionless and
    modal coordinates in metres; see `flexcore::beam::modal` for every field's meaning."""
    spec = _beam(length, linear_density, flexural_rigidity, modes, boundary, damping_ratio)
    return _flexpy.modal_parts(spec, tip_mass=tip_mass, tip_inertia=tip_inertia)


def _explicit(modal: Mapping[str, Any]) -> Any:
    """An explicit modal description with its arrays as float64 arrays; anything but a
    mapping as it is (Rust refuses it, naming `modal`; it also names a missing field)."""
    if not isinstance(modal, Mapping):
        return modal
    return {k: (np.ascontiguousarray(v, dtype=np.float64) if not np.isscalar(v) else v)
            for k, v in modal.items()}  # fmt: skip


__all__ = ["BOUNDARIES", "modal_parts"]
