"""Linear design on the exact linearization: LQR through python-control.

`lqr` checks what the Riccati equation needs before python-control sees the problem (without
slycot, python-control accepts an indefinite `Q` or a negative definite `R` and returns a
gain that does not minimise anything):

- `Q` symmetric positive semidefinite and `R` symmetric positive definite, symmetry and
  definiteness judged relative to the matrix's size (`_REL_TOL = 1e-10` times its largest
  absolute eigenvalue, at least 1e-10 absolute for `Q`'s eigenvalues; an `R` eigenvalue must
  exceed that tolerance);
- `(A, B)` stabilisable (Popov-Belevitch-Hautus test: for every eigenvalue `s` of `A` with
  `Re s >= -1e-9 max(1, |s|)`, `[A - s I, B]` has full row rank, its smallest singular value
  above `1e-9` times the norm of `[A, B]`).

Each refusal is a `flexarm.errors.ParameterError` (a `ValueError`) naming the matrix.
"""

from __future__ import annotations

from typing import Any, Literal, overload

import numpy as np

from ._validation import as_float_array, require_finite
from .errors import ParameterError
from .models import Model

_REL_TOL = 1e-10
_PBH_TOL = 1e-9


def _symmetric_eigenvalues(m: np.ndarray, name: str) -> tuple[np.ndarray, float]:
    """Eigenvalues of the symmetric `m` and the tolerance to judge their sign with."""
    scale = float(np.max(np.abs(m))) if m.size else 0.0
    asym = float(np.max(np.abs(m - m.T))) if m.size else 0.0
    if asym > _REL_TOL * max(scale, 1e-300):
        raise ParameterError(
            f"{name} is invalid: expected a symmetric matrix, got max |{name} - {name}^T| = "
            f"{asym:.3g} (largest entry {scale:.3g})"
        )
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    return eig, _REL_TOL * max(float(np.max(np.abs(eig))), 1.0)


def check_weights(q: np.ndarray, r: np.ndarray) -> None:
    """Refuse `Q` not symmetric positive semidefinite or `R` not symmetric positive definite
    (`ParameterError` naming the matrix and its smallest eigenvalue)."""
    eig_q, tol_q = _symmetric_eigenvalues(q, "Q")
    if eig_q.min() < -tol_q:
        raise ParameterError(
            f"Q is invalid: expected a symmetric positive semidefinite matrix, got smallest "
            f"eigenvalue {eig_q.min():.6g}"
        )
    eig_r, _ = _symmetric_eigenvalues(r, "R")
    tol_r = _REL_TOL * max(float(np.max(np.abs(eig_r))), 1e-300)
    if eig_r.min() <= tol_r:
        raise ParameterError(
            f"R is invalid: expected a symmetric positive definite matrix, got smallest "
            f"eigenvalue {eig_r.min():.6g}"
        )


def check_stabilizable(a: np.ndarray, b: np.ndarray) -> None:
    """Refuse `(A, B)` with an unstable or marginal mode that `B` cannot move (PBH test;
    `ParameterError` naming `(A, B)` and the eigenvalue)."""
    n = a.shape[0]
    norm = max(float(np.linalg.norm(np.hstack([a, b]), 2)), 1e-300)
    for s in np.linalg.eigvals(a):
        if s.real < -_PBH_TOL * max(1.0, abs(s)):
            continue
        pencil = np.hstack([a - s * np.eye(n), b.astype(complex)])
        sigma = np.linalg.svd(pencil, compute_uv=False)
        if sigma[n - 1] <= _PBH_TOL * norm:
            raise ParameterError(
                f"(A, B) is invalid: expected a stabilisable pair, got the mode at "
                f"s = {complex(s):.6g} that the inputs cannot move (smallest singular value "
                f"of [A - s I, B] {sigma[n - 1]:.3g}, norm of [A, B] {norm:.3g})"
            )


def _weights(nx: int, nu: int, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    q = np.eye(nx) if Q is None else as_float_array(Q, "Q")
    r = np.eye(nu) if R is None else as_float_array(R, "R")
    if q.ndim == 1:
        q = np.diag(q)
    r = np.atleast_2d(r)
    if q.shape != (nx, nx):
        raise ValueError(f"Q must have shape ({nx}, {nx}), got {q.shape}")
    if r.shape != (nu, nu):
        raise ValueError(f"R must have shape ({nu}, {nu}), got {r.shape}")
    require_finite(q, "Q")
    require_finite(r, "R")
    return q, r


def lqr_design(
    a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`control.lqr(A, B, Q, R)` after the checks of this module: `(K (nu, nx), S (nx, nx),
    E (nx,))`, gain, Riccati solution and closed-loop eigenvalues."""
    check_weights(q, r)
    check_stabilizable(a, b)
    import control  # deferred: python-control takes about a second to import

    k, s, e = control.lqr(a, b, q, r)
    return (
        np.asarray(k, dtype=np.float64),
        np.asarray(s, dtype=np.float64),
        np.asarray(e).reshape(-1),
    )


def _state_space_matrices(sys: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """`(A, B)` of a python-control `StateSpace` (continuous time), `None` for anything else.
    python-control is not imported for a flexarm model (it takes about a second)."""
    if not hasattr(sys, "A") or not hasattr(sys, "B") or isinstance(sys, Model):
        return None
    import control  # deferred: python-control takes about a second to import

    if not isinstance(sys, control.StateSpace):
        return None
    if sys.isdtime(strict=True):
        raise ParameterError(
            f"sys is invalid: expected a continuous-time StateSpace, got dt = {sys.dt} "
            "(for a sampled system use control.dlqr)"
        )
    return np.asarray(sys.A, dtype=np.float64), np.asarray(sys.B, dtype=np.float64)


@overload
def lqr(
    model: Model | Any,
    x_eq: Any = ...,
    Q: Any = ...,
    R: Any = ...,
    u_eq: Any = ...,
    *,
    full: Literal[False] = ...,
) -> np.ndarray: ...
@overload
def lqr(
    model: Model | Any,
    x_eq: Any = ...,
    Q: Any = ...,
    R: Any = ...,
    u_eq: Any = ...,
    *,
    full: Literal[True],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
def lqr(
    model: Model | Any,
    x_eq: Any = None,
    Q: Any = None,
    R: Any = None,
    u_eq: Any = None,
    *,
    full: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LQR gain `K (nu, nx)` for `u = u_eq - K (x - x_eq)` on the exact linearization at
    `(x_eq, u_eq)` (`control.lqr`). `Q` defaults to the identity `(nx, nx)` (a vector is its
    diagonal), `R` to `(nu, nu)`.

    `model` may also be a continuous-time python-control `StateSpace`, called as python-control
    calls it: `fa.lqr(sys, Q, R)` (or `Q=`, `R=`), the gain of `u = -K x` for its `(A, B)`;
    there is no equilibrium then (`u_eq` is refused), and the checks below apply the same.

    `full=True` returns `(K, S, E)` as `control.lqr` does: the gain, the Riccati solution
    `S (nx, nx)` (the cost-to-go is `x~' S x~`) and the closed-loop eigenvalues `E (nx,)`
    (complex). The default stays `K` alone so that `K = fa.lqr(...)` keeps working.

    Raises `ParameterError` (a `ValueError`) naming `Q`, `R` or `(A, B)` when `Q` is not
    symmetric positive semidefinite, `R` not symmetric positive definite or the
    linearization not stabilisable (see the module docstring for the tolerances).
    """
    matrices = _state_space_matrices(model)
    if matrices is not None:
        a, b = matrices
        if u_eq is not None:
            raise TypeError("u_eq is not used with a StateSpace (its model is u = -K x)")
        if x_eq is not None:  # python-control's positional order: lqr(sys, Q, R)
            if R is not None:
                raise TypeError("lqr(sys, Q, R) takes at most Q and R after a StateSpace")
            Q, R = x_eq, Q
        q, r = _weights(a.shape[0], b.shape[1], Q, R)
    else:
        if x_eq is None:
            raise TypeError("lqr() needs the equilibrium x_eq for a flexarm model")
        x_eq = model.check_state(x_eq, "x_eq")
        a, b = model.linearization(x_eq, u_eq)
        q, r = _weights(model.nx, model.nu, Q, R)
    k, s, e = lqr_design(a, b, q, r)
    return (k, s, e) if full else k


__all__ = ["lqr", "lqr_design"]
