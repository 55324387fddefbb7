"""Transmission (invariant) zeros from the Rosenbrock system matrix.

`P(s) = [[A - s I, B], [C, D]]`; a finite `z` is a zero when `rank P(z)` drops below the
normal rank of `P` (its rank for almost every `s`).  The zeros are computed as the finite
generalized eigenvalues of the pencil `([[A, B], [C, D]], diag(I, 0))` after the orthogonal
reduction of Emami-Naeini & Van Dooren (Automatica 18, 1982): the reduction removes the
infinite zero structure (which makes the unreduced pencil's infinite eigenvalues defective and
numerically ill-conditioned: a Jordan block of size r+1 for a SISO system of relative degree r
is perturbed to finite values of size ~eps^(-1/(r+1))) and handles non-square systems.  After
the reduction `D` is square and invertible, so the reduced pencil has exactly as many
infinite eigenvalues as inputs, all semisimple, and the finite ones are identified by count.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from ..errors import DegenerateSystemError
from ._lti import abcd

__all__ = ["DegenerateSystemError", "system_matrix", "normal_rank", "transmission_zeros"]

_DEFAULT_RTOL = 1e-10


def system_matrix(sys_or_A, B=None, C=None, D=None, *, s: complex = 0.0) -> np.ndarray:
    """Rosenbrock matrix `P(s) = [[A - s I, B], [C, D]]`, shape `(n + p, n + m)`."""
    A, B, C, D = abcd(sys_or_A, B, C, D)
    n = A.shape[0]
    return np.block([[A - s * np.eye(n), B], [C, D]])


def _scale(A, B, C, D) -> float:
    P = np.block([[A, B], [C, D]])
    return max(float(np.linalg.norm(P, 2)) if P.size else 0.0, 1.0)


def normal_rank(
    sys_or_A,
    B=None,
    C=None,
    D=None,
    *,
    rtol: float = _DEFAULT_RTOL,
    samples: int = 3,
    seed: int = 12345,
) -> int:
    """Normal rank of `P(s)`: its maximal numerical rank over random complex `s` (a zero is
    hit with probability zero).

    `s` is drawn at a few moduli - 1, the geometric mean and the maximum of the nonzero
    `|eig(A)|` - because at `|s| >> ||A||` the `-s I` block dominates and `P(s)`
    becomes numerically rank deficient (for flexible models with widely spread modes).
    Singular values below `rtol * ||P(s)||_2` count as zero.
    """
    A, B, C, D = abcd(sys_or_A, B, C, D)
    n = A.shape[0]
    rng = np.random.default_rng(seed)
    lam = np.abs(np.linalg.eigvals(A)) if n else np.zeros(0)
    lam = lam[lam > 1e-12 * max(float(lam.max(initial=0.0)), 1.0)]
    radii = [1.0]
    if lam.size:
        radii += [float(np.exp(np.mean(np.log(lam)))), float(lam.max())]
    best = 0
    for rad in radii:
        for _ in range(samples):
            s = rad * complex(rng.normal(), rng.normal())
            P = system_matrix(A, B, C, D, s=s)
            if P.size == 0:
                continue
            sv = np.linalg.svd(P, compute_uv=False)
            best = max(best, int(np.sum(sv > rtol * max(sv[0], 1e-300))))
    return best


def _pow2(x):
    return np.exp2(np.round(np.log2(x)))


def _balance(A, B, C, D, rtol):
    """Zero-preserving scaling: diagonal similarity balancing of `A` (`matrix_balance`,
    powers of two, exact) and power-of-two scaling of the columns of `B` and rows of `C`
    to unit size.  Rows/columns below `rtol` times the largest are first set to zero (they
    are below the rank tolerance; scaling them up would turn rounding noise into data)."""
    n = A.shape[0]
    if n:
        A, (sc, _) = linalg.matrix_balance(A, permute=False, separate=True)
        B = B / sc[:, None]
        C = C * sc[None, :]
    CD = np.hstack([C, D])
    rn = np.linalg.norm(CD, axis=1)
    keep = rn > rtol * max(rn.max(initial=0.0), 1e-300)
    CD = np.where(keep[:, None], CD / _pow2(np.where(keep, rn, 1.0))[:, None], 0.0)
    C, D = CD[:, :n], CD[:, n:]
    BD = np.vstack([B, D])
    cn = np.linalg.norm(BD, axis=0)
    keep = cn > rtol * max(cn.max(initial=0.0), 1e-300)
    BD = np.where(keep[None, :], BD / _pow2(np.where(keep, cn, 1.0))[None, :], 0.0)
    return A, BD[:n], C, BD[n:]


def _reduce(A, B, C, D, tol):
    """One-sided reduction: return `(A, B, C, D)` with the same finite invariant zeros and
    `D` of full row rank (Emami-Naeini & Van Dooren, procedure `reduce`)."""
    while True:
        n, p = A.shape[0], C.shape[0]
        if p == 0:
            return A, B, C, D
        U, sv, _ = (
            np.linalg.svd(D, full_matrices=True) if D.size else (np.eye(p), np.zeros(0), None)
        )
        sigma = int(np.sum(sv > tol))
        Cb, Db = U.T @ C, U.T @ D
        C1, D1, C2 = Cb[:sigma], Db[:sigma], Cb[sigma:]
        if C2.shape[0] == 0:
            return A, B, C, D
        if n == 0:
            # the remaining rows of [C D] are zero: they never change the rank of P(s)
            return A, B, C1, D1
        _, sv2, V2h = np.linalg.svd(C2, full_matrices=True)
        rho = int(np.sum(sv2 > tol))
        if rho == 0:
            return A, B, C1, D1
        V = V2h.T
        V = np.hstack([V[:, rho:], V[:, :rho]])  # last rho columns span the row space of C2
        At, Bt, Ct = V.T @ A @ V, V.T @ B, C1 @ V
        k = n - rho
        # C2 x = 0 forces x2 = 0; the equations of x2 become new outputs (x1-dependent)
        A, B, C, D = (
            At[:k, :k],
            Bt[:k],
            np.vstack([Ct[:, :k], At[k:, :k]]),
            np.vstack([D1, Bt[k:]]),
        )


def _reduced_system(A, B, C, D, tol):
    """Alternate the reduction on the system and on its dual until `D` is square and
    invertible (or the state is exhausted)."""
    for _ in range(4 * (A.shape[0] + 2)):
        A, B, C, D = _reduce(A, B, C, D, tol)
        At, Bt, Ct, Dt = _reduce(A.T, C.T, B.T, D.T, tol)
        A, B, C, D = At.T, Ct.T, Bt.T, Dt.T
        p, m = D.shape
        if p == m and (p == 0 or np.linalg.svd(D, compute_uv=False)[-1] > tol):
            return A, B, C, D
        if A.shape[0] == 0:
            return A, B, C, D
    return A, B, C, D


def transmission_zeros(
    sys_or_A, B=None, C=None, D=None, *, rtol: float = _DEFAULT_RTOL, zero_atol: float = 1e-12
) -> np.ndarray:
    """Finite transmission (invariant) zeros of `(A, B, C, D)` in rad/s (complex, sorted by
    real then imaginary part).

    Works for SISO, square and non-square MIMO systems of full normal rank.  The system is
    first balanced (exact power-of-two scalings, which leave the zeros unchanged).  Limits:
    in double precision, stiff models with very high relative degree (>~ 20, e.g. the tip of
    a 30-segment lumped beam) lose a few zeros.

    **Parameters**

    - `sys_or_A`: `control.StateSpace` or `A` (n, n); then `B` (n, m), `C` (p, n),
      `D` (p, m) (default 0).
    - `rtol`: rank threshold relative to `||[[A, B], [C, D]]||_2` used by the reduction.
    - `zero_atol`: `C` and `D` with all entries `<= zero_atol` (absolute, output units per
      state unit) count as identically zero.  Absolute because rounding noise in an output
      that is stationary at the operating point (`tip_y` of the upright Acrobot gives
      `1.8e-16`) cannot be told from a small genuine gain by the matrices alone.

    **Raises**

    DegenerateSystemError (a `ValueError`) if `C` and `D` are identically zero, or if the
    normal rank of `P(s)` is below `min(n + p, n + m)` (e.g. an output that no input
    reaches, two identical outputs, `G(s) = 0`): then every `s` is a "zero".
    """
    A, B, C, D = abcd(sys_or_A, B, C, D)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if p == 0 or m == 0:
        raise DegenerateSystemError("system has no outputs or no inputs")
    if np.max(np.abs(np.hstack([C, D]))) <= zero_atol:
        raise DegenerateSystemError(
            "output linearization is identically zero (C = 0, D = 0): the output is "
            "stationary to first order at this operating point, its zeros are undefined"
        )
    A, B, C, D = _balance(A, B, C, D, rtol)  # exact scalings: zeros and ranks unchanged
    nr = normal_rank(A, B, C, D, rtol=rtol)
    if nr < min(n + p, n + m):
        raise DegenerateSystemError(
            f"Rosenbrock matrix is singular for every s (normal rank {nr} < "
            f"{min(n + p, n + m)}): the transfer matrix is rank deficient, e.g. G(s) = 0 or "
            "dependent outputs/inputs"
        )
    tol = rtol * _scale(A, B, C, D)
    Ar, Br, Cr, Dr = _reduced_system(A, B, C, D, tol)
    nf = Ar.shape[0]
    if nf == 0:
        return np.zeros(0, dtype=complex)
    pr, mr = Dr.shape
    if pr != mr:  # cannot happen for full normal rank; guard anyway
        raise DegenerateSystemError(f"reduction ended with non-square D {Dr.shape}")
    L = np.block([[Ar, Br], [Cr, Dr]])
    E = np.zeros_like(L)
    E[:nf, :nf] = np.eye(nf)
    alpha, beta = linalg.eig(L, E, right=False, homogeneous_eigvals=True)
    # exactly nf finite eigenvalues: keep the nf largest |beta| / |(alpha, beta)|
    w = np.abs(beta) / np.maximum(np.hypot(np.abs(alpha), np.abs(beta)), 1e-300)
    idx = np.argsort(-w)[:nf]
    z = alpha[idx] / beta[idx]
    z = np.where(np.abs(z.imag) <= 1e-12 * np.maximum(1.0, np.abs(z)), z.real + 0j, z)
    return z[np.lexsort((z.imag, z.real))].astype(complex)
