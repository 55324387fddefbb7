"""Small helpers to accept either a `control.StateSpace` or raw matrices."""

from __future__ import annotations

import numpy as np

__all__ = ["abcd"]


def abcd(sys_or_A, B=None, C=None, D=None):
    """Return float64 `(A (n,n), B (n,m), C (p,n), D (p,m))` from a StateSpace or matrices.

    `D` defaults to zeros.  Raises `ValueError` on inconsistent shapes.
    """
    if B is None and hasattr(sys_or_A, "A") and hasattr(sys_or_A, "B"):
        A, B, C, D = sys_or_A.A, sys_or_A.B, sys_or_A.C, sys_or_A.D
    else:
        A = sys_or_A
        if B is None or C is None:
            raise ValueError("give a StateSpace or the matrices A, B, C (and optionally D)")
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1) if n else np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    C = C.reshape(-1, n) if n else np.atleast_2d(C)
    if D is None:
        D = np.zeros((C.shape[0], B.shape[1]))
    D = np.asarray(D, dtype=float).reshape(C.shape[0], B.shape[1])
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got {A.shape}")
    return A, B, C, D
