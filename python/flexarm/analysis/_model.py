"""Duck-typed model protocol used by `flexarm.analysis` and small helpers around it.

The analysis layer never imports the native extension; any object with the attributes below
works (the Rust-backed models, or the pure-numpy reference models of the tests).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "MechanicalModel",
    "as_input_vector",
    "output_labels",
    "stacked_output",
    "stacked_output_jacobian",
    "state_labels",
    "input_labels",
]


@runtime_checkable
class MechanicalModel(Protocol):
    """What the analysis functions need from a model (all arrays float64, SI units).

    `M(q) qdd + h(q, qd) = B(q) u` with `q` of shape `(nq,)` and the state
    `x = [q, qd]` of shape `(nx,) = (2 nq,)`.
    """

    nq: int
    nu: int
    nx: int
    n_joints: int

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...  # (nq, nq), kg m^2 / kg

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...  # (nq,), N m / N

    def input_matrix(self, q: np.ndarray) -> np.ndarray: ...  # (nq, nu)

    def forward_dynamics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray: ...  # (nx,)

    def output(self, x: np.ndarray, name: str) -> np.ndarray: ...  # (ny,)

    def linearization(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def output_jacobian(self, x: np.ndarray, name: str) -> np.ndarray: ...  # (ny, nx)


def as_input_vector(model, u) -> np.ndarray:
    """Broadcast a scalar or array input to shape `(model.nu,)` float64."""
    u_arr = np.asarray(0.0 if u is None else u, dtype=float)
    if u_arr.ndim == 0:
        u_arr = np.full(model.nu, float(u_arr))
    u_arr = u_arr.reshape(-1)
    if u_arr.shape != (model.nu,):
        raise ValueError(f"input has shape {u_arr.shape}, expected ({model.nu},)")
    return u_arr


def _as_output_list(outputs) -> list[str]:
    if isinstance(outputs, str):
        return [outputs]
    return list(outputs)


def state_labels(model) -> list[str]:
    """State names from `model.state_names()` or `q0.., dq0..` if the model has none."""
    if hasattr(model, "state_names"):
        return [str(s) for s in model.state_names()]
    nq = model.nq
    extra = [f"z{i}" for i in range(model.nx - 2 * nq)]
    return [f"q{i}" for i in range(nq)] + [f"dq{i}" for i in range(nq)] + extra


def input_labels(model) -> list[str]:
    """Input names from `model.input_names()` or `u0, u1, ..`."""
    if hasattr(model, "input_names"):
        return [str(s) for s in model.input_names()]
    return [f"u{i}" for i in range(model.nu)]


def output_labels(model, outputs: Sequence[str] | str, x: np.ndarray | None = None) -> list[str]:
    """Unique signal names for the stacked outputs (`model.output_names(name)` if present)."""
    labels: list[str] = []
    for name in _as_output_list(outputs):
        if hasattr(model, "output_names"):
            sub = [str(s) for s in model.output_names(name)]
        else:
            ny = np.size(model.output(np.zeros(model.nx) if x is None else x, name))
            sub = [name] if ny == 1 else [f"{name}[{i}]" for i in range(ny)]
        labels.extend(sub)
    # python-control requires unique signal names without '.' (e.g. "point:0.5")
    labels = [lab.replace(".", "_") for lab in labels]
    seen: dict[str, int] = {}
    unique = []
    for lab in labels:
        if lab in seen:
            seen[lab] += 1
            unique.append(f"{lab}#{seen[lab]}")
        else:
            seen[lab] = 0
            unique.append(lab)
    return unique


def stacked_output(model, x: np.ndarray, outputs: Sequence[str] | str) -> np.ndarray:
    """Concatenate `model.output(x, name)` over the output names; shape `(ny,)`."""
    parts = [
        np.atleast_1d(np.asarray(model.output(x, n), dtype=float)) for n in _as_output_list(outputs)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def stacked_output_jacobian(model, x: np.ndarray, outputs: Sequence[str] | str) -> np.ndarray:
    """Stack `model.output_jacobian(x, name)`; shape `(ny, nx)`."""
    parts = [
        np.atleast_2d(np.asarray(model.output_jacobian(x, n), dtype=float))
        for n in _as_output_list(outputs)
    ]
    if not parts:
        return np.zeros((0, model.nx))
    C = np.vstack(parts)
    if C.shape[1] != model.nx:
        raise ValueError(f"output Jacobian has {C.shape[1]} columns, expected nx={model.nx}")
    return C
