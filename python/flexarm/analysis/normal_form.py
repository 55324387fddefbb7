"""Byrnes-Isidori normal form of a linear system `xdot = A x + B u`, `y = C x`.

With vector relative degree `r = (r_1, .., r_m)` (square, decoupling matrix `L` with rows
`C_i A^(r_i-1) B` invertible) the coordinates

```
xi  = [C_1; C_1 A; ..; C_1 A^(r_1-1); ..; C_m A^(r_m-1)] x     (sum r_i rows)
eta = N x,   N B = 0,   [Xi; N] invertible                      (n - sum r_i rows)
```

give `xi_i^j' = xi_i^(j+1)`, `xi_i^(r_i)' = (row of A_z) z + L_i u` and
`eta' = A_eta_xi xi + A_zd eta` with no `u` (because `N B = 0`).  Holding `y = 0`
forces `xi = 0`, so `eta' = A_zd eta` is the zero dynamics: the eigenvalues of `A_zd` are
the transmission zeros.  `N` is an orthonormal basis of the left null space of `B`
complementary to the rows `C_i A^k` (`k < r_i - 1`), which lie in that null space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ._lti import abcd
from .relative_degree import relative_degree

__all__ = ["LinearNormalForm", "normal_form"]


@dataclass
class LinearNormalForm:
    """`z = T x = [xi; eta]`; `A_z = T A T^-1` (n, n), `B_z = T B` (n, m),
    `C_z = C T^-1` (m, n).

    Attributes: `orders` (r_i), `n_xi = sum r_i`, `decoupling_matrix` (m, m),
    `A_zd = A_z[n_xi:, n_xi:]` the zero-dynamics matrix, `A_eta_xi = A_z[n_xi:, :n_xi]`.
    """

    T: np.ndarray
    T_inv: np.ndarray
    A_z: np.ndarray
    B_z: np.ndarray
    C_z: np.ndarray
    orders: tuple
    decoupling_matrix: np.ndarray

    @property
    def n_xi(self) -> int:
        return int(sum(self.orders))

    @property
    def A_zd(self) -> np.ndarray:
        return self.A_z[self.n_xi :, self.n_xi :]

    @property
    def A_eta_xi(self) -> np.ndarray:
        return self.A_z[self.n_xi :, : self.n_xi]

    @property
    def zeros(self) -> np.ndarray:
        """Eigenvalues of `A_zd` (rad/s), sorted by real then imaginary part."""
        z = (
            np.linalg.eigvals(self.A_zd).astype(complex)
            if self.A_zd.size
            else np.zeros(0, dtype=complex)
        )
        return z[np.lexsort((z.imag, z.real))]

    def chain_slices(self) -> list[slice]:
        """Slices of `z` holding each output's chain `[y_i, y_i', .., y_i^(r_i-1)]`."""
        out, k = [], 0
        for r in self.orders:
            out.append(slice(k, k + r))
            k += r
        return out


def normal_form(sys_or_A, B=None, C=None, *, rtol: float = 1e-10) -> LinearNormalForm:
    """Compute the linear normal form (see module docstring).

    Raises `ValueError` if the vector relative degree is not well defined (non-square system,
    output not reached by the input, or singular decoupling matrix).
    """
    A, B, C, D = abcd(sys_or_A, B, C)
    n = A.shape[0]
    rd = relative_degree(A, B, C, rtol=rtol)
    if not rd.well_defined:
        raise ValueError(f"normal form needs a well-defined vector relative degree: {rd.reason}")
    rows, low = [], []
    for i, r in enumerate(rd.orders):
        v = C[i].copy()
        for k in range(r):
            rows.append(v)
            if k < r - 1:
                low.append(v)
            v = v @ A
    Xi = np.array(rows).reshape(-1, n)
    Z = linalg.null_space(B.T)  # (n, n - m): columns z with z^T B = 0
    if low:
        Y = np.array(low) @ Z  # coordinates of the lower chain rows inside span(Z)
        comp = linalg.null_space(Y)  # orthogonal complement inside span(Z)
    else:
        comp = np.eye(Z.shape[1])
    N = (Z @ comp).T
    T = np.vstack([Xi, N])
    if T.shape != (n, n):
        raise ValueError(f"internal error: T has shape {T.shape}")
    cond = np.linalg.cond(T)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(f"normal-form transformation is ill-conditioned (cond {cond:.2e})")
    T_inv = np.linalg.inv(T)
    return LinearNormalForm(
        T, T_inv, T @ A @ T_inv, T @ B, C @ T_inv, rd.orders, rd.decoupling_matrix
    )
