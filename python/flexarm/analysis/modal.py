"""Modal analysis of the linearized mechanical pair `(M, K)`: `K phi = omega^2 M phi`.

`M` (nq, nq) is the (SPD) mass matrix at the operating point and `K = d(h - B u)/dq` the
tangent stiffness (elastic plus gravity).  `scipy.linalg.eigh(K, M)` gives real
`omega^2` and mass-normalized shapes `Phi^T M Phi = I`, `Phi^T K Phi = diag(omega^2)`.
`omega^2 ~ 0` are rigid-body modes; `omega^2 < 0` are divergent (unstable) modes, e.g.
the upright Acrobot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ._model import as_input_vector

__all__ = ["ModalResult", "modal_analysis", "modal_analysis_at", "modal_state_space"]


@dataclass
class ModalResult:
    """`omega2` (k,) in (rad/s)^2 ascending; `shapes` (nq, k) mass-normalized columns;
    `rigid` (k,) bool for `|omega2| <= rigid_tol * max |omega2|`."""

    omega2: np.ndarray
    shapes: np.ndarray
    rigid: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        """Natural frequencies (rad/s); 0 for rigid modes, NaN for divergent ones."""
        w = np.where(self.rigid, 0.0, self.omega2)
        with np.errstate(invalid="ignore"):
            return np.where(w >= 0, np.sqrt(np.abs(w)), np.nan)

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)

    @property
    def divergent(self) -> np.ndarray:
        """Modes with `omega^2 < 0` (exponential divergence rate `sqrt(-omega2)` 1/s)."""
        return (~self.rigid) & (self.omega2 < 0)


def modal_analysis(M, K, *, rigid_tol: float = 1e-9, sym_tol: float = 1e-8) -> ModalResult:
    """Generalized symmetric eigenproblem `K phi = omega^2 M phi` (`scipy.linalg.eigh`).

    `M` must be SPD; `K` symmetric to `sym_tol` (relative), else `ValueError` (a
    non-symmetric tangent stiffness, e.g. from a follower load, has no real modal basis).
    """
    M = np.atleast_2d(np.asarray(M, dtype=float))
    K = np.atleast_2d(np.asarray(K, dtype=float))
    sk = max(np.max(np.abs(K)), 1e-300)
    if np.max(np.abs(K - K.T)) > sym_tol * sk:
        raise ValueError("K is not symmetric: no real modal decomposition")
    if np.max(np.abs(M - M.T)) > sym_tol * np.max(np.abs(M)):
        raise ValueError("M is not symmetric")
    w2, Phi = linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    for j in range(Phi.shape[1]):  # deterministic signs: largest entry positive
        k = np.argmax(np.abs(Phi[:, j]))
        if Phi[k, j] < 0:
            Phi[:, j] = -Phi[:, j]
    scale = max(np.max(np.abs(w2)), 1e-300)
    rigid = np.abs(w2) <= rigid_tol * scale
    return ModalResult(w2, Phi, rigid)


def modal_analysis_at(model, x_eq, u_eq=0.0, **kwargs) -> ModalResult:
    """Modal analysis of a model at an equilibrium: `M = model.mass_matrix(q_eq)` and
    `K = -M A_qq` from the exact linearization (`A_qq = d qdd / dq`)."""
    nq = model.nq
    x_eq = np.asarray(x_eq, dtype=float)
    A, _ = model.linearization(x_eq, as_input_vector(model, u_eq))
    M = np.asarray(model.mass_matrix(x_eq[:nq]), dtype=float)
    K = -M @ np.asarray(A, dtype=float)[nq:, :nq]
    return modal_analysis(M, K, **kwargs)


def modal_state_space(modes: ModalResult, Bq, Cq=None, Cv=None, *, zeta=0.0, D=None):
    """First-order modal model with states `z = [eta_1, eta_1', eta_2, eta_2', ..]`.

    **Parameters**

    - `modes`: from `modal_analysis`; `q = Phi eta`.
    - `Bq`: `(nq, m)` input matrix; modal inputs `Phi^T Bq`.
    - `Cq`, `Cv`: `(p, nq)` position / velocity output maps (`y = Cq q + Cv qd`).
    - `zeta`: modal damping ratio (scalar or (k,)), used unless a physical damping `D` (nq, nq)
      is given (then `Phi^T D Phi`, which need not be diagonal).

    Returns `(A (2k, 2k), B (2k, m), C (p, 2k), T (2 nq, 2k))` with `x = [q, qd] = T z`.
    """
    Phi = modes.shapes
    nq, k = Phi.shape
    Bq = np.asarray(Bq, dtype=float).reshape(nq, -1)
    w2 = np.where(modes.rigid, 0.0, modes.omega2)
    if D is not None:
        Dm = Phi.T @ np.asarray(D, dtype=float) @ Phi
    else:
        zeta = np.broadcast_to(np.asarray(zeta, dtype=float), (k,))
        Dm = np.diag(2 * zeta * np.sqrt(np.abs(w2)))
    A = np.zeros((2 * k, 2 * k))
    pos, vel = np.arange(0, 2 * k, 2), np.arange(1, 2 * k, 2)
    A[pos, vel] = 1.0
    A[np.ix_(vel, pos)] = -np.diag(w2)
    A[np.ix_(vel, vel)] = -Dm
    B = np.zeros((2 * k, Bq.shape[1]))
    B[vel] = Phi.T @ Bq
    T = np.zeros((2 * nq, 2 * k))
    T[:nq, pos] = Phi
    T[nq:, vel] = Phi
    p = 0 if Cq is None and Cv is None else np.atleast_2d(Cq if Cq is not None else Cv).shape[0]
    Cq = np.zeros((p, nq)) if Cq is None else np.atleast_2d(np.asarray(Cq, dtype=float))
    Cv = np.zeros((p, nq)) if Cv is None else np.atleast_2d(np.asarray(Cv, dtype=float))
    C = np.hstack([Cq, Cv]) @ T
    return A, B, C, T
