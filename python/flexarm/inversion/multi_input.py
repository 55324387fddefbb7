"""Nonlinear stable inversion with several inputs (the two-link flexible chain): `nu` outputs
`y = C q` driven by `nu` torques.

The first iterate is the linear stable inverse: the same driven zero dynamics and boundary
conditions (`nonlinear.solve_driven`) for the model linearized at rest, a linear
boundary-value problem that Newton's method solves in one step. Its window follows from the
linear zero dynamics at rest: `t_pre = ln(1 / accuracy) / sigma_u` with `sigma_u` the
smallest positive real part of their eigenvalues (the unstable zeros), `t_post` likewise
from the stable ones. Newton's method on the nonlinear zero dynamics then starts from it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError
from .nonlinear import NonlinearInversion, _Driven, grid_residual, solve_driven, trajectory_of
from .trajectories import PiecewisePolynomial, check_smoothness

__all__ = ["multi_input_inversion"]


class _Linearized:
    """`qdd = A_q x + B_q u`: `model` linearized at rest (`x = 0`, `u = 0`), with the
    methods `_Driven` calls (`M = I`, `h = -A_q x`, `B = B_q`)."""

    def __init__(self, model) -> None:
        self.nq, self.nu, self.nx = model.nq, model.nu, model.nx
        A, B = model.linearization(np.zeros(model.nx), np.zeros(model.nu))
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float).reshape(self.nx, self.nu)

    def mass_matrix(self, q) -> np.ndarray:
        return np.eye(self.nq)

    def input_matrix(self, q) -> np.ndarray:
        return self.B[self.nq :]

    def bias(self, q, qd) -> np.ndarray:
        return -self.A[self.nq :] @ np.concatenate([q, qd])

    def forward_dynamics(self, x, u) -> np.ndarray:
        return self.A @ x + self.B @ u

    def linearization(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        return self.A, self.B


def _window(drv: _Driven, t0: float, accuracy: float) -> tuple[float, float, np.ndarray]:
    """`(t_pre, t_post, eigenvalues)` of the linear zero dynamics at rest at `y_d(t0)`."""
    k = drv.k
    lam = np.linalg.eigvals(drv.jacobian(t0, drv.rest(t0, np.zeros(k))))
    re = lam.real
    if np.any(np.abs(re) <= 1e-9 * np.maximum(1.0, np.abs(lam))):
        on_axis = lam[np.argmin(np.abs(re))]
        raise ParameterError(
            f"the zero dynamics have an eigenvalue on the imaginary axis ({on_axis:.6g} rad/s): "
            "no bounded stable inverse (add damping or choose another output)"
        )
    depth = np.log(1.0 / accuracy)
    t_pre = depth / np.min(re[re > 0]) if np.any(re > 0) else 0.0
    t_post = depth / np.min(-re[re < 0]) if np.any(re < 0) else 0.0
    return float(t_pre), float(t_post), lam


def multi_input_inversion(
    model,
    C: np.ndarray,
    trajectories: Sequence[PiecewisePolynomial],
    *,
    dt: float,
    t_pre: float | None,
    t_post: float | None,
    accuracy: float,
    tol: float,
    max_nodes: int,
    mesh_every: int,
) -> NonlinearInversion:
    """The nonlinear stable inverse of `y = C q` (`C` `(nu, nq)`) for `y_d = trajectories`
    (one per input); called by `nonlinear_stable_inversion` for `nu > 1`, whose parameters
    these are. The result's `linear` is the linear first iterate."""
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt = {dt!r} is invalid: expected a number > 0 (s)")
    if not (0 < accuracy < 1):
        raise ParameterError(f"accuracy = {accuracy!r} is invalid: expected 0 < accuracy < 1")
    for tr in trajectories:
        check_smoothness(tr, 2)
    lin_drv = _Driven(_Linearized(model), C, trajectories)
    if np.linalg.matrix_rank(C @ lin_drv.model.input_matrix(None)) < C.shape[0]:
        raise ParameterError(
            "C M^-1 B is singular at rest: the outputs do not all have relative degree 2"
        )
    start = min(tr.start for tr in trajectories)
    end = max(tr.end for tr in trajectories)
    pre, post, _ = _window(lin_drv, start, accuracy)
    t_pre = pre if t_pre is None else float(t_pre)
    t_post = post if t_post is None else float(t_post)
    n = int(np.ceil((end + t_post - (start - t_pre)) / dt)) + 1
    t = start - t_pre + dt * np.arange(n)
    k = lin_drv.k
    zero_guess = np.zeros((2 * k, t.size))
    lin_res = solve_driven(lin_drv, t, zero_guess, tol=tol, max_nodes=max_nodes,
                           mesh_every=mesh_every)  # fmt: skip
    Z_lin = lin_res.sol(t)
    x_lin, u_lin = trajectory_of(lin_drv, t, Z_lin)
    Y = lin_drv.y(t)
    linear = NonlinearInversion(
        t=t, x=x_lin, u=u_lin, y=Y[0].T, converged=True, iterations=int(lin_res.niter),
        residual=float(np.max(lin_res.rms_residuals)), nodes=int(lin_res.x.size),
        message=str(lin_res.message), linear=None, correction=0.0,
        initial_residual=grid_residual(lin_drv, t, zero_guess),
    )  # fmt: skip
    drv = _Driven(model, C, trajectories)
    res = solve_driven(drv, t, Z_lin, tol=tol, max_nodes=max_nodes, mesh_every=mesh_every)
    x, u = trajectory_of(drv, t, res.sol(t))
    return NonlinearInversion(
        t=t, x=x, u=u, y=Y[0].T, converged=True, iterations=int(res.niter),
        residual=float(np.max(res.rms_residuals)), nodes=int(res.x.size),
        message=str(res.message), linear=linear,
        correction=float(np.max(np.abs(u - u_lin))),
        initial_residual=grid_residual(drv, t, Z_lin),
    )  # fmt: skip
