"""High-gain static output feedback `u = -g y`: eigenvalues of `A - g B C` versus `g`.

For a square system with `D = 0` and `n_z` finite transmission zeros, as `g -> inf`
`n_z` closed-loop eigenvalues tend to the zeros and `n - n_z` tend to infinity.  For a SISO
system of relative degree `r` and high-frequency gain `b = C A^(r-1) B` the infinite
branches follow `s^r ~ -g b` (`r` asymptotes at the angles of the `r`-th roots of
`-b`).  The seed text writes `A + g B C`: that is positive feedback (`sign=+1` here); the
finite limits are the same zeros but the infinite asymptotes rotate by `pi / r`, e.g. for the
Acrobot with `y = theta1` (`r = 2`, `b = -0.75`) negative feedback sends one branch to
`+inf` on the real axis and positive feedback sends both up the imaginary axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ._lti import abcd
from .relative_degree import relative_degree
from .zeros import transmission_zeros

__all__ = ["HighGainLocus", "high_gain_locus"]


@dataclass
class HighGainLocus:
    """Root locus of `A + sign * g B C` (`sign = -1`: `u = -g y`).

    **Attributes**

    - `gains`: `(G,)` feedback gains (N m per output unit).
    - `branches`: `(G, n)` complex closed-loop eigenvalues, column `j` tracked continuously in g.
    - `zeros`: `(n_z,)` transmission zeros.
    - `to_zero`: `(n,)` int: index into `zeros` the branch tends to, or -1 for infinity.
    - `distance_to_zero`: `(n,)` `|lambda_j(g_max) - zero|` for finite branches (NaN otherwise).
    - `sign`: -1 or +1.
    - `relative_degree`, `hf_gain`: SISO only: `r` and `b = C A^(r-1) B` (else None).
    """

    gains: np.ndarray
    branches: np.ndarray
    zeros: np.ndarray
    to_zero: np.ndarray
    distance_to_zero: np.ndarray
    sign: int
    relative_degree: int | None = None
    hf_gain: float | None = None
    open_loop_poles: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_infinite(self) -> int:
        """Number of branches that go to infinity (`n - n_z`)."""
        return int(np.sum(self.to_zero < 0))

    @property
    def final(self) -> np.ndarray:
        """Eigenvalues at the largest gain, (n,)."""
        return self.branches[-1]

    def converged(self, rtol: float = 1e-3) -> bool:
        """All finite branches within `rtol (1 + |z|)` of their zero at the largest gain."""
        fin = self.to_zero >= 0
        z = self.zeros[self.to_zero[fin]]
        return bool(np.all(self.distance_to_zero[fin] <= rtol * (1 + np.abs(z))))

    def asymptotes(self, g: float | None = None) -> np.ndarray:
        """SISO: predicted infinite eigenvalues `(sign * g * b)^(1/r)` (all `r` roots) at
        gain `g` (default the largest gain).  Only the leading term: O(1) offsets remain."""
        if self.relative_degree is None:
            raise ValueError("asymptotes are implemented for SISO systems")
        g = self.gains[-1] if g is None else g
        r = self.relative_degree
        c = complex(self.sign * g * self.hf_gain)
        return np.roots([1.0] + [0.0] * (r - 1) + [-c])


def _track(prev, new):
    cost = np.abs(prev[:, None] - new[None, :])
    _, col = linear_sum_assignment(cost)
    return new[col]


def high_gain_locus(
    sys_or_A,
    B=None,
    C=None,
    *,
    gains=None,
    g_min: float = 1e-2,
    g_max: float = 1e6,
    num: int = 400,
    sign: int = -1,
    zeros=None,
) -> HighGainLocus:
    """Sweep `A + sign g B C` over log-spaced gains and classify the branches.

    **Parameters**

    - `sys_or_A`: square `control.StateSpace` (`D = 0`) or `A, B, C`.
    - `gains`: explicit increasing gains; default `logspace(log10 g_min, log10 g_max, num)`.
    - `sign`: -1 for `u = -g y` (closed loop `A - g B C`, the correct reading), +1 for the
      seed's `A + g B C`.
    - `zeros`: transmission zeros if already known (else computed).

    Classification: at the largest gain the `n - n_z` eigenvalues of largest modulus are the
    infinite branches; the others are matched to the zeros by minimum total distance.
    """
    A, B, C, D = abcd(sys_or_A, B, C)
    if B.shape[1] != C.shape[0]:
        raise ValueError("static output feedback u = -g y needs as many inputs as outputs")
    if sign not in (-1, 1):
        raise ValueError("sign must be -1 or +1")
    n = A.shape[0]
    g = (
        np.asarray(gains, dtype=float)
        if gains is not None
        else np.logspace(np.log10(g_min), np.log10(g_max), num)
    )
    z = transmission_zeros(A, B, C, D) if zeros is None else np.asarray(zeros, dtype=complex)
    BC = B @ C
    br = np.empty((g.size, n), dtype=complex)
    prev = np.linalg.eigvals(A).astype(complex)
    poles = prev.copy()
    for k, gk in enumerate(g):
        ev = np.linalg.eigvals(A + sign * gk * BC).astype(complex)
        prev = _track(prev, ev)
        br[k] = prev
    last = br[-1]
    nz = z.size
    to_zero = -np.ones(n, dtype=int)
    dist = np.full(n, np.nan)
    order = np.argsort(np.abs(last))  # finite branches: the nz smallest at g_max
    fin = order[:nz]
    if nz:
        rows, cols = linear_sum_assignment(np.abs(last[fin][:, None] - z[None, :]))
        to_zero[fin[rows]] = cols
        dist[fin[rows]] = np.abs(last[fin[rows]] - z[cols])
    r = b = None
    if B.shape[1] == 1:
        rd = relative_degree(A, B, C)
        if rd.well_defined:
            r = rd.orders[0]
            b = float(rd.decoupling_matrix[0, 0])
    return HighGainLocus(g, br, z, to_zero, dist, sign, r, b, poles)
