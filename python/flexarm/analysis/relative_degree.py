"""Relative degree: linear (`C A^(k-1) B`) and nonlinear at a point for mechanical models.

Linear, output row `i`: `r_i` is the smallest `k` with `C_i A^(k-1) B != 0`, i.e. the
number of times `y_i` must be differentiated before `u` appears.  The vector relative degree
`(r_1, .., r_p)` is well defined when the decoupling matrix with rows `C_i A^(r_i-1) B` is
square and nonsingular; then the system has `n - sum r_i` finite zeros.

Nonlinear, mechanical model `M qdd + h = B u`, output `y = c(q)` with `J = dc/dq`:
`xdot = f(x) + g(x) u` with `f = [qd; -M^-1 h]` and `g = [0; M^-1 B]`.  Since `c` does
not depend on `qd`, `L_g h = 0` always; `y' = J qd` and
`y'' = J qdd + Jdot qd`, so `L_g L_f h = J M^-1 B` exactly.  If that vanishes, the higher
coefficients `L_g L_f^k h` (k >= 2) are evaluated by nested central differences of
`L_f h = J qd` along `f` and `g`.  The relative degree at `x` is well defined only if
the lower coefficients vanish on a neighbourhood of `x`, not only at `x`; this is checked
at a few nearby points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._lti import abcd
from ._model import as_input_vector

__all__ = ["RelativeDegree", "relative_degree", "relative_degree_at"]


@dataclass
class RelativeDegree:
    """Result of a relative-degree computation.

    **Attributes**

    - `orders`: per output row, `r_i` (int) or `None` if no `k <= max_order` was found.
    - `decoupling_matrix`: `(p, m)` rows `L_g L_f^(r_i-1) h_i` (`C_i A^(r_i-1) B`); NaN rows
      where `r_i` is None.
    - `well_defined`: vector relative degree exists (all orders found, decoupling matrix square
      and nonsingular, and - nonlinear case - lower coefficients vanish near `x`).
    - `reason`: human-readable explanation when not well defined.
    - `coefficients`: list over `k = 1..` of the (p, m) arrays `L_g L_f^(k-1) h`.
    """

    orders: tuple
    decoupling_matrix: np.ndarray
    well_defined: bool
    reason: str = ""
    coefficients: list = field(default_factory=list)

    @property
    def total(self) -> int | None:
        """`sum r_i` (None if some order is missing)."""
        return None if any(r is None for r in self.orders) else int(sum(self.orders))

    @property
    def scalar(self) -> int | None:
        """The relative degree of a single-output system."""
        if len(self.orders) != 1:
            raise ValueError("scalar relative degree only for one output")
        return self.orders[0]


def _finish(orders, coeffs_at_order, m, rtol, extra_reason=""):
    p = len(orders)
    Dm = np.full((p, m), np.nan)
    for i, r in enumerate(orders):
        if r is not None:
            Dm[i] = coeffs_at_order[i]
    reason = extra_reason
    ok = not extra_reason
    if any(r is None for r in orders):
        ok = False
        reason = reason or "some output is not reached by the input within max_order"
    elif p != m:
        ok = False
        reason = reason or f"decoupling matrix is {p}x{m}, not square"
    else:
        sv = np.linalg.svd(Dm, compute_uv=False)
        if sv[-1] <= rtol * max(sv[0], 1e-300) * max(p, 1):
            ok = False
            cond = sv[0] / max(sv[-1], 1e-300)
            reason = reason or f"decoupling matrix is singular (cond {cond:.2e})"
    return tuple(orders), Dm, ok, reason


def relative_degree(sys_or_A, B=None, C=None, *, rtol: float = 1e-10) -> RelativeDegree:
    """Vector relative degree of `xdot = A x + B u`, `y = C x` (`D` must be 0).

    `v B` with `v = C_i A^(k-1)` counts as zero when `||v B|| <= rtol ||v|| ||B||`.
    Normalizing by the actual `||v||` (not by the bound `||C_i|| ||A||^(k-1)`) keeps the
    test meaningful for badly scaled realizations (companion forms, stiff flexible modes);
    the rounding noise of exact zeros measured on such cases is <= 3e-12 relative.  Orders are
    searched up to `n`; beyond that the output is not reached by the input (`None`).
    Limit: with stiff modes and very high relative degree (>~ 20) the true coefficient can
    drop below the noise (a 30-segment lumped beam tip reports 40 instead of 32).
    """
    A, B, C, D = abcd(sys_or_A, B, C)
    if np.any(D != 0):
        raise ValueError(
            "relative degree with D != 0 is 0 for the rows with D_i != 0; "
            "this function assumes D = 0"
        )
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    nB = np.linalg.norm(B, 2)
    nC = np.linalg.norm(C, 2)
    zero_row = [np.linalg.norm(C[i]) <= rtol * nC for i in range(p)]
    orders: list = [None] * p
    rows: list = [None] * p
    coeffs = []
    V = C.copy()  # rows C_i A^(k-1) / scale_i (renormalized each step against overflow)
    logscale = np.zeros(p)
    for k in range(1, n + 1):
        G = V @ B
        with np.errstate(over="ignore"):
            coeffs.append(G * np.exp(logscale)[:, None])
        for i in range(p):
            if zero_row[i] or orders[i] is not None:
                continue
            thr = rtol * np.linalg.norm(V[i]) * nB
            if np.linalg.norm(G[i]) > thr:
                orders[i], rows[i] = k, coeffs[-1][i]
        if all(r is not None or z for r, z in zip(orders, zero_row, strict=True)):
            break
        V = V @ A
        nv = np.linalg.norm(V, axis=1)
        nv = np.where(nv > 0, nv, 1.0)
        V = V / nv[:, None]
        logscale += np.log(nv)
    why = ""
    if any(zero_row):
        why = f"output rows {[i for i, z in enumerate(zero_row) if z]} are identically zero"
    o, Dm, ok, reason = _finish(orders, rows, m, rtol, why)
    return RelativeDegree(o, Dm, ok, reason, coeffs)


def _dir_deriv(fun, x, v, eps):
    nv = np.linalg.norm(v)
    if nv == 0.0:
        return np.zeros_like(fun(x))
    d = v / nv
    return nv * (fun(x + eps * d) - fun(x - eps * d)) / (2.0 * eps)


def relative_degree_at(
    model,
    x,
    output,
    *,
    weights=None,
    u=0.0,
    max_order: int = 4,
    rtol: float = 1e-6,
    rtol_exact: float = 1e-10,
    eps: float = 1e-3,
    neighborhood: float = 0.05,
    n_probe: int = 8,
    seed: int = 0,
) -> RelativeDegree:
    """Relative degree at the state `x` of a mechanical model for the output `y = c(q)`.

    **Parameters**

    - `model`: duck-typed mechanical model.
    - `x`: `(nx,)` state (rad, rad/s).
    - `output`: output name (`model.output`/`output_jacobian`), which must not depend on qd.
    - `weights`: optional (p, ny) matrix, the output is `weights @ c(q)` (e.g. `[[1, 1]]` on
      `"joint"` for theta1 + theta2).
    - `u`: input about which the drift `f` is taken (`f(x) = forward_dynamics(x, u)`).
    - `max_order`: largest relative degree tried (`L_g L_f^(max_order-1) h`).
    - `rtol_exact`: zero threshold for `r = 2` (`J M^-1 B`, exact up to rounding).
    - `rtol`: zero threshold for `r >= 3` (`r - 1` nested central differences with step
      `eps`: truncation ~eps^2 = 1e-6 and rounding ~1e-16 / eps^(r-1) relative), both
      relative to `||J_i|| ||M^-1 B|| ||A||^(r-2)`.
    - `neighborhood`, `n_probe`: the lower-order coefficients are re-evaluated at `n_probe` random
      states within `neighborhood` (rad, rad/s) of `x`; if they do not vanish there the
      relative degree is not well defined at `x` (`well_defined = False`).  This probe is
      a heuristic: it finds coefficients that vanish only on a thin set through `x`
      (e.g. the Acrobot's `theta1 + 0.6 theta2` at `theta2 = 0`), it proves nothing.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    nq, nu = model.nq, model.nu
    u_vec = as_input_vector(model, u)
    W = None if weights is None else np.atleast_2d(np.asarray(weights, dtype=float))

    def jac_q(xx):
        J = np.atleast_2d(np.asarray(model.output_jacobian(xx, output), dtype=float))
        if W is not None:
            J = W @ J
        return J

    J0 = jac_q(x)
    if np.max(np.abs(J0[:, nq:])) > 1e-12 * max(1.0, np.max(np.abs(J0))):
        raise ValueError("relative_degree_at needs an output y = c(q) independent of qd")
    p = J0.shape[0]

    def f(xx):
        return np.asarray(model.forward_dynamics(xx, u_vec), dtype=float)

    def gcols(xx):
        # g(x) = [0; M^-1 B]: the input columns of the exact linearization (f is affine in u)
        return np.asarray(model.linearization(xx, u_vec)[1], dtype=float).reshape(model.nx, nu)

    def phi1(xx):  # L_f h = J(q) qd
        return jac_q(xx)[:, :nq] @ xx[nq : 2 * nq]

    def make_phi(k):
        if k == 1:
            return phi1
        prev = make_phi(k - 1)
        return lambda xx: _dir_deriv(prev, xx, f(xx), eps)

    def coeff(r, xx):
        """L_g L_f^(r-1) h at xx, shape (p, nu)."""
        if r == 1:  # L_g h = 0: c does not depend on qd, g has no q-components
            return np.zeros((p, nu))
        G = gcols(xx)
        if r == 2:  # exact: J M^-1 B
            return jac_q(xx)[:, :nq] @ G[nq : 2 * nq]
        phik = make_phi(r - 1)
        return np.column_stack([_dir_deriv(phik, xx, G[:, j], eps) for j in range(nu)])

    A0, B0 = model.linearization(x, u_vec)
    nA = max(np.linalg.norm(A0, 2), 1.0)
    nB = max(np.linalg.norm(B0, 2), 1e-300)

    def threshold(r, i):
        tol = rtol_exact if r <= 2 else rtol
        return tol * np.linalg.norm(J0[i, :nq]) * nB * nA ** max(r - 2, 0)

    nJ = np.linalg.norm(J0[:, :nq], 2)
    zero_row = [np.linalg.norm(J0[i, :nq]) <= rtol_exact * nJ for i in range(p)]
    orders: list = [None] * p
    rows: list = [None] * p
    coeffs = []
    for r in range(1, max_order + 1):
        Cr = coeff(r, x)
        coeffs.append(Cr)
        for i in range(p):
            if orders[i] is None and not zero_row[i] and np.linalg.norm(Cr[i]) > threshold(r, i):
                orders[i], rows[i] = r, Cr[i]
        if all(o is not None or z for o, z in zip(orders, zero_row, strict=True)):
            break

    # Well-definedness: lower-order coefficients must vanish near x, not only at x.
    reason = ""
    if any(zero_row):
        reason = (
            f"output rows {[i for i, z in enumerate(zero_row) if z]} have a zero "
            "Jacobian at x (stationary output)"
        )
    rng = np.random.default_rng(seed)
    for _ in range(n_probe if any(r is not None and r > 2 for r in orders) else 0):
        xp = x + neighborhood * rng.standard_normal(x.shape)
        for i, r in enumerate(orders):
            if r is None:
                continue
            for k in range(2, r):
                if np.linalg.norm(coeff(k, xp)[i]) > threshold(k, i):
                    reason = (
                        f"output {i}: L_g L_f^{k - 1} h vanishes at x but not nearby; "
                        "the relative degree is not defined at x"
                    )
                    break
            if reason:
                break
        if reason:
            break
    exact = all(r == 2 for r in orders if r is not None)
    o, Dm, ok, why = _finish(orders, rows, nu, rtol_exact if exact else rtol, reason)
    return RelativeDegree(o, Dm, ok, why, coeffs)
