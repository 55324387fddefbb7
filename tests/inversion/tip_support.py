"""Shared models and an independent linear simulator for the inversion tests (issue 16)."""

from __future__ import annotations

import numpy as np
from scipy import linalg

import flexarm as fa

# docs/design.md's example link.
LINK = dict(length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1,
            tip_mass=0.1)  # fmt: skip


def link(modes: int = 3, zeta: float = 0.0) -> fa.FlexibleLink:
    return fa.FlexibleLink(**LINK, modes=modes, damping_ratio=zeta)


def simulate_linear(A, B, u_of_t, x0, knots, per_piece: int, nodes: int = 8) -> tuple:
    """`x' = A x + B u(t)` from `x0` on the sorted `knots` (s), `per_piece` steps between
    consecutive knots: exact matrix-exponential propagation of the state plus Gauss-Legendre
    quadrature (`nodes` points, exact for polynomials of degree 2 nodes - 1) of the input
    convolution `int expm(A (h - s)) B u(t + s) ds`. Independent of the inversion code: it
    only calls `u_of_t` on arrays of times. Returns `(t, x (T, n))`."""
    n = A.shape[0]
    g, w = np.polynomial.legendre.leggauss(nodes)
    ts, xs = [knots[0]], [np.asarray(x0, float)]
    x = np.asarray(x0, float)
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        h = (b - a) / per_piece
        Phi = linalg.expm(A * h)
        s = 0.5 * h * (g + 1.0)
        kernels = [
            linalg.expm(A * (h - sj)) @ B[:, 0] * (0.5 * h * wj)
            for sj, wj in zip(s, w, strict=True)
        ]
        starts = a + h * np.arange(per_piece)
        u = np.asarray(u_of_t((starts[:, None] + s[None, :]).reshape(-1))).reshape(per_piece, nodes)
        for i in range(per_piece):
            x = Phi @ x + sum(kernels[j] * u[i, j] for j in range(nodes))
            ts.append(starts[i] + h)
            xs.append(x.copy())
    return np.array(ts), np.array(xs).reshape(-1, n)
