"""Time-varying LQR along a trajectory: the finite-horizon discrete Riccati recursion on the
linearization along `x_d(t)`, at the trajectory's sample rate.

The plant is linearized at every sample, `A_k, B_k = linearization(x_d[k], u_ff[k])`, and
discretised with a zero-order hold over the sample interval `dt`, `x_{k+1} - x_d[k+1] ~
Ad_k (x_k - x_d[k]) + Bd_k (u_k - u_ff[k])`. The cost `sum_k dt (e_k' Q e_k + v_k' R v_k) +
e_N' Qf e_N` (the continuous cost's rectangle rule, so `Q` and `R` mean what they mean for
`flexarm.linear.lqr`) is minimised backward in time,

`K_k = (R dt + Bd_k' P_{k+1} Bd_k)^{-1} Bd_k' P_{k+1} Ad_k`,
`P_k = Q dt + Ad_k' P_{k+1} (Ad_k - Bd_k K_k)`,

from `P_N = Qf`. By default `Qf` is the infinite-horizon (discrete algebraic Riccati) cost at
the last sample, so the gain joins the constant LQR that holds the end state; with any `Qf`
on a linear model the gains converge, away from the horizon's end, to the constant
discrete-time LQR gain (`control.dlqr` of the ZOH plant), which approaches the continuous
`flexarm.linear.lqr` gain as `dt -> 0`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from ..errors import ParameterError

__all__ = ["time_varying_lqr", "zoh"]


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation `(Ad, Bd)` of `xdot = A x + B u` over `dt`
    (s), from the exponential of the block matrix `[[A, B], [0, 0]] dt`."""
    nx, nu = B.shape
    block = np.zeros((nx + nu, nx + nu))
    block[:nx, :nx] = A
    block[:nx, nx:] = B
    e = scipy.linalg.expm(block * dt)
    return e[:nx, :nx], e[:nx, nx:]


def _weight(w: Any, n: int, name: str) -> np.ndarray:
    w = np.eye(n) if w is None else np.asarray(w, dtype=float)
    w = np.diag(w) if w.ndim == 1 else w
    if w.shape != (n, n) or not np.all(np.isfinite(w)):
        raise ParameterError(f"{name} has shape {w.shape}; expected ({n}, {n}) or ({n},), finite")
    if np.min(np.linalg.eigvalsh(0.5 * (w + w.T))) < -1e-12 * max(1.0, np.max(np.abs(w))):
        raise ParameterError(f"{name} must be symmetric positive semi-definite")
    return 0.5 * (w + w.T)


def time_varying_lqr(
    model: Any,
    x_d: Any,
    u_ff: Any,
    dt: float,
    Q: Any = None,
    R: Any = None,
    *,
    Qf: Any = None,
) -> np.ndarray:
    """Gains `K` `(n, nu, nx)` (N m per state unit) of the finite-horizon LQR along the
    trajectory `x_d` `(n, nx)`, `u_ff` `(n, nu)` or `(n,)` (N m) sampled every `dt` (s), for
    `flexarm.controllers.TrajectoryTracking(t_start, dt, x_d, u_ff, K)`; see the module docs.
    `Q` `(nx, nx)` or `(nx,)` and `R` `(nu, nu)` or `(nu,)` the cost weights (identity by
    default; `R` positive definite), `Qf` `(nx, nx)` the terminal cost (default: the discrete
    algebraic Riccati solution at the last sample). The last row of `K` is the gain at the
    last sample, computed from `P_N` as the rows before."""
    x_d = np.asarray(x_d, dtype=float)
    u_ff = np.asarray(u_ff, dtype=float)
    nx, nu = model.nx, model.nu
    if x_d.ndim != 2 or x_d.shape[1] != nx or x_d.shape[0] < 2:
        raise ParameterError(f"x_d has shape {x_d.shape}; expected (n >= 2, nx = {nx})")
    n = x_d.shape[0]
    u_ff = u_ff.reshape(n, -1) if u_ff.size == n * nu else u_ff
    if u_ff.shape != (n, nu):
        raise ParameterError(f"u_ff has shape {u_ff.shape}; expected ({n}, {nu})")
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt = {dt} is invalid: expected a finite number > 0 (s)")
    Qd = _weight(Q, nx, "Q") * dt
    Rd = _weight(R, nu, "R") * dt
    if np.min(np.linalg.eigvalsh(Rd)) <= 0:
        raise ParameterError("R must be symmetric positive definite")
    A, B = model.linearization_batch(np.ascontiguousarray(x_d), np.ascontiguousarray(u_ff))
    Ad = np.empty_like(A)
    Bd = np.empty_like(B)
    for k in range(n):
        Ad[k], Bd[k] = zoh(A[k], B[k], dt)
    if Qf is None:
        P = scipy.linalg.solve_discrete_are(Ad[-1], Bd[-1], Qd, Rd)
    else:
        P = _weight(Qf, nx, "Qf")
    K = np.empty((n, nu, nx))
    # The last gain uses the last sample's plant against P_N; each earlier one its own.
    for k in range(n - 1, -1, -1):
        a, b = Ad[k], Bd[k]
        bp = b.T @ P
        K[k] = np.linalg.solve(Rd + bp @ b, bp @ a)
        P = Qd + a.T @ P @ (a - b @ K[k])
        P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(K)):
        raise ParameterError("the Riccati recursion diverged (is the linearization stabilizable?)")
    return K
