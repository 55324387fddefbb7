"""Gain design and shape normalisation shared by the tracking laws (values are checked by
Rust): which joint each input drives, PD gains from a natural frequency and damping ratio, the
joint inertia they are scaled by, selecting a reference's entries for the driven joints."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from ..models import Model
from ..references import as_reference
from ._base import NativeController


def actuated_joints(model: Model) -> list[int]:
    """The joint each input drives, in input order, read off `B(q)` at rest (the largest
    entry of each column over the joint rows)."""
    b = np.asarray(model.input_matrix(np.zeros(model.nq))).reshape(model.nq, model.nu)
    return [int(np.argmax(np.abs(b[: model.n_joints, k]))) for k in range(model.nu)]


def select_joints(value: Any, joints: list[int]) -> Any:
    """`[value[j] for j in joints]` for a per-joint list; a number (or `None`) unchanged."""
    return value if not isinstance(value, list) else [value[j] for j in joints]


def joint_inertia(model: Model, q: Any, joints: list[int]) -> np.ndarray:
    """The diagonal entries `M[j, j](q)` (kg m^2) of the mass matrix at `q (nq,)` for
    `joints`: the inertia a torque-level PD loop on joint `j` sees, to first order."""
    m = model.mass_matrix(np.asarray(q, dtype=np.float64)[: model.nq])
    return np.array([m[j, j] for j in joints])


def pd_gains(
    natural_frequency: Any, damping_ratio: float, n: int, inertia: Any = None
) -> tuple[list[float], list[float]]:
    """PD gains placing each loop `J e'' + kd e' + kp e = 0` at natural frequency `w` (rad/s,
    a number or `(n,)`) and damping ratio `z`: `kp = J w^2`, `kd = 2 z w J`, with `J` the
    joint inertia `(n,)` (kg m^2, torque-level laws such as `JointPD`; gains in N m/rad and
    N m s/rad) or 1 when `inertia` is `None` (acceleration-level laws such as
    `ComputedTorque`, `CollocatedPFL`; gains in 1/s^2 and 1/s). Returns `(kp, kd)` as lists of
    `n` floats."""
    w = np.broadcast_to(np.asarray(natural_frequency, dtype=np.float64), (n,))
    j = np.ones(n) if inertia is None else np.asarray(inertia, dtype=np.float64)
    return (j * w**2).tolist(), (2.0 * damping_ratio * w * j).tolist()


def broadcast(value: Any, n: int) -> Any:
    """A number as `(n,)` (one entry per loop); anything else as given: Rust checks the type,
    shape (`(n,)`, or `(n, n)` for a gain matrix) and values, naming the parameter."""
    if isinstance(value, numbers.Real) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return np.full(n, float(value))
    return value


def real(value: Any, name: str) -> float:
    """`value` as a float; `TypeError` naming `name` if it is not a number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    return float(value)


class Tracking(NativeController):
    """Shared constructor of the tracking controllers: a reference (or a set point) and gains."""

    def __init__(self, reference: Any, kp: Any, kd: Any) -> None:
        self.reference = as_reference(reference)
        self.kp = kp
        self.kd = kd


__all__ = [
    "Tracking",
    "actuated_joints",
    "broadcast",
    "joint_inertia",
    "pd_gains",
    "real",
    "select_joints",
]
