"""Nonlinear stable inversion (Devasia, Chen and Paden 1996) of an output `y = C q`.

With `y = y_d(t)` imposed, the configuration is `q = C^+ y_d(t) + N eta` (`N` an orthonormal
basis of `ker C`) and the accelerations and the input follow from the saddle-point system
`[[M, -B], [C, 0]] [qdd; u] = [-h; y_d'']`: the zero dynamics driven by the trajectory,
`eta'' = N^T qdd(t, eta, eta')`. The stable inverse is the solution that leaves the rest state
of `y_d(start)` along its unstable manifold and reaches the rest state of `y_d(end)` along its
stable manifold. Devasia, Chen and Paden find it by a fixed-point iteration around the linear
stable inverse; here the same two-point boundary-value problem is solved by Newton's method on
the whole trajectory (collocation, `scipy.integrate.solve_bvp`), started from the linear
inverse, with the boundary conditions of the linearized zero dynamics at each end (the
component along the stable subspace vanishes at the start, along the unstable subspace at the
end). The Newton iterations, the collocation residual and the distance from the linear
solution are reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import integrate, interpolate, linalg, optimize

from ..controllers.io_linearization import output_map
from ..errors import NumericalError, ParameterError
from .linear import LinearInversion, linear_system, stable_inversion
from .trajectories import PiecewisePolynomial

__all__ = ["NonlinearInversion", "nonlinear_stable_inversion"]


@dataclass
class NonlinearInversion:
    """The nonlinear stable inverse on a grid.

    `t` `(T,)` (s), `x` `(T, nx)` desired states (absolute, not deviations), `u` `(T, nu)`
    feedforward (N m), `y` `(T, ny)` desired outputs. Convergence: `converged`, `iterations`
    (Newton iterations of the collocation solver), `residual` (largest relative collocation
    residual), `nodes` (mesh size), `message`; `initial_residual` the same measure for the
    first iterate, the linear inverse, in the nonlinear equations (`grid_residual`), so the
    Newton iteration's progress reads `initial_residual -> residual`; `linear` the linear
    stable inverse it started from (for several inputs the collocation solution of the
    linearized model, a `NonlinearInversion` itself, whose `linear` is `None`) and
    `correction` `max |u - u_linear|` (N m), the size of the nonlinear effect.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    converged: bool
    iterations: int
    residual: float
    nodes: int
    message: str
    linear: LinearInversion | NonlinearInversion | None
    correction: float
    initial_residual: float


class _Driven:
    """The zero dynamics of `y = C q` driven by `y_d(t)` (vectorized over mesh nodes)."""

    def __init__(self, model, C: np.ndarray, trajectories: Sequence[PiecewisePolynomial]):
        self.model = model
        self.C = C
        self.N = linalg.null_space(C)
        self.Cp = np.linalg.pinv(C)
        self.traj = list(trajectories)
        self.m, self.nq = C.shape
        self.k = self.N.shape[1]

    def y(self, t: np.ndarray) -> np.ndarray:
        """`(3, m, len(t))`: `y_d, y_d', y_d''`."""
        return np.stack([tr.derivatives(t, 2) for tr in self.traj], axis=1)

    def solve(self, t: float, eta, etad, Y) -> tuple[np.ndarray, ...]:
        """`(q, qd, qdd, u)` at one node; `Y` `(3, m)`."""
        model, m, nq = self.model, self.m, self.nq
        q = self.Cp @ Y[0] + self.N @ eta
        qd = self.Cp @ Y[1] + self.N @ etad
        M = np.asarray(model.mass_matrix(q), dtype=float)
        B = np.asarray(model.input_matrix(q), dtype=float).reshape(nq, -1)
        h = np.asarray(model.bias(q, qd), dtype=float)
        K = np.block([[M, -B], [self.C, np.zeros((m, B.shape[1]))]])
        sol = np.linalg.solve(K, np.concatenate([-h, Y[2]]))
        return q, qd, sol[:nq], sol[nq:]

    def _state(self, eta, etad, Y) -> np.ndarray:
        return np.concatenate([self.Cp @ Y[0] + self.N @ eta, self.Cp @ Y[1] + self.N @ etad])

    def _affine(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`qdd = a + b u` at `x`: `a` `(nq,)` and `b` `(nq, nu)` from `nu + 1`
        forward-dynamics calls (the accelerations are affine in `u`)."""
        nq, nu = self.nq, self.m
        fd = self.model.forward_dynamics
        a = np.asarray(fd(x, np.zeros(nu)))[nq:]
        b = np.empty((nq, nu))
        for i in range(nu):
            b[:, i] = np.asarray(fd(x, np.eye(nu)[i]))[nq:] - a
        return a, b

    def _input(self, a: np.ndarray, b: np.ndarray, ydd: np.ndarray) -> np.ndarray:
        """`u` `(nu,)` with `C (a + b u) = y_d''`."""
        if self.m == 1:
            return np.array([(ydd[0] - self.C[0] @ a) / (self.C[0] @ b[:, 0])])
        return np.linalg.solve(self.C @ b, ydd - self.C @ a)

    def rhs(self, t: np.ndarray, z: np.ndarray) -> np.ndarray:
        """`[eta', eta'']` at the nodes: `qdd = a + b u` from `nu + 1` forward-dynamics
        calls and `u` from `C qdd = y_d''`."""
        k = self.k
        out = np.empty_like(z)
        out[:k] = z[k:]
        Y = self.y(t)
        for j in range(t.size):
            x = self._state(z[:k, j], z[k:, j], Y[:, :, j])
            a, b = self._affine(x)
            u = self._input(a, b, Y[2, :, j])
            out[k:, j] = self.N.T @ (a + b @ u)
        return out

    def rhs_jacobian(self, t: np.ndarray, z: np.ndarray) -> np.ndarray:
        """`(2k, 2k, nodes)` exact Jacobian of `rhs` from the model's linearization: with
        `u*(x)` keeping `C qdd = y_d''`, `d qdd / dx = (I - B (C B)^-1 C) A_q`."""
        k, nq = self.k, self.nq
        Y = self.y(t)
        out = np.zeros((2 * k, 2 * k, t.size))
        out[:k, k:, :] = np.eye(k)[:, :, None]
        Nb = linalg.block_diag(self.N, self.N)
        for j in range(t.size):
            x = self._state(z[:k, j], z[k:, j], Y[:, :, j])
            a, b = self._affine(x)
            u = self._input(a, b, Y[2, :, j])
            A, B = self.model.linearization(x, u)
            Aq = np.asarray(A)[nq:]
            Bq = np.asarray(B)[nq:].reshape(nq, self.m)
            P = np.eye(nq) - Bq @ np.linalg.solve(self.C @ Bq, self.C)
            out[k:, :, j] = self.N.T @ P @ Aq @ Nb
        return out

    def rest(self, t: float, eta_guess: np.ndarray) -> np.ndarray:
        """The rest point `eta` of the zero dynamics with `y` held at `y_d(t)`."""
        Y = self.y(np.array([t]))[:, :, 0]
        Y[1:] = 0.0
        zero = np.zeros(self.k)

        def f(eta):
            return self.N.T @ self.solve(t, eta, zero, Y)[2]

        sol = optimize.root(f, eta_guess, method="hybr", options={"xtol": 1e-14})
        if np.max(np.abs(f(sol.x)), initial=0.0) > 1e-9:
            raise NumericalError(f"no rest point of the zero dynamics found at t = {t:g} s")
        return sol.x

    def jacobian(self, t: float, eta: np.ndarray, step: float = 1e-6) -> np.ndarray:
        """`(2k, 2k)` Jacobian of the zero dynamics at rest `(eta, 0)`, `y` held at `y_d(t)`."""
        k = self.k
        z0 = np.concatenate([eta, np.zeros(k)])
        J = np.empty((2 * k, 2 * k))
        tt = np.array([t])
        hold = _Held(self, t)
        for j in range(2 * k):
            dz = np.zeros(2 * k)
            dz[j] = step
            J[:, j] = (hold.rhs(tt, (z0 + dz)[:, None]) - hold.rhs(tt, (z0 - dz)[:, None]))[
                :, 0
            ] / (2 * step)
        return J


class _Held(_Driven):
    """The zero dynamics with `y` held at rest at `y_d(t_hold)`."""

    def __init__(self, driven: _Driven, t_hold: float) -> None:
        self.__dict__.update(driven.__dict__)
        self._Y = driven.y(np.array([t_hold]))
        self._Y[1:] = 0.0

    def y(self, t: np.ndarray) -> np.ndarray:
        return np.repeat(self._Y, t.size, axis=2)


def _boundary_rows(J: np.ndarray, keep: str) -> np.ndarray:
    """Rows `W` with `W z = 0` iff `z` lies in the `keep` ("stable"/"unstable") invariant
    subspace of `J`: an orthonormal basis of its orthogonal complement."""
    _, U, n = linalg.schur(J, output="real", sort="lhp" if keep == "stable" else "rhp")
    return U[:, n:].T


def nonlinear_stable_inversion(
    model,
    output,
    trajectory: PiecewisePolynomial | Sequence[PiecewisePolynomial],
    *,
    dt: float,
    t_pre: float | None = None,
    t_post: float | None = None,
    accuracy: float = 1e-8,
    tol: float = 1e-6,
    max_nodes: int = 20000,
    mesh_every: int = 4,
) -> NonlinearInversion:
    """The nonlinear stable inverse of an output `y = C q` (one component per input) for
    `y_d = trajectory` on `[start - t_pre, end + t_post]`. With several inputs (the two-link
    flexible chain) the first iterate is the linear inverse by the same collocation on the
    linearization at rest, and the window comes from its zeros (`multi_input`).

    **Parameters**

    - `model`: a mechanical model (`M(q) qdd + h = B u`; e.g. `fa.FlexibleLink`,
      `fa.PlanarChain`), at rest at `x = 0` with zero input (a horizontal arm).
    - `output`: an output name linear in `q` (`"tip_angle"`, `"point:0.7"`, ...) or `C`
      `(nu, nq)`.
    - `trajectory`: one `PiecewisePolynomial` per output (a single one for one output).
    - `dt` (s): the output grid; `t_pre`, `t_post`, `accuracy`: as in `stable_inversion`
      (the window is that of the linear inverse on the first output, which starts the Newton
      iteration).
    - `tol`: relative collocation tolerance of `solve_bvp`; `max_nodes`: its mesh limit;
      `mesh_every`: the initial mesh takes every `mesh_every`-th point of the linear grid.

    Raises `NumericalError` when Newton's method does not converge (with its message).
    """
    trajs = [trajectory] if isinstance(trajectory, PiecewisePolynomial) else list(trajectory)
    C = output_map(model, output)
    if C.ndim != 2 or C.shape[1] != model.nq:
        # This solver uses C itself (no native law checks it here).
        raise ParameterError(
            f"output = C of shape {C.shape} is invalid: expected (nu, nq) = "
            f"({model.nu}, {model.nq})"
        )
    if C.shape[0] != model.nu or len(trajs) != C.shape[0]:
        raise ParameterError(
            f"output has {C.shape[0]} components and {len(trajs)} trajectories were given: "
            f"expected one per input (nu = {model.nu})"
        )
    if model.nu > 1:
        from .multi_input import multi_input_inversion  # it builds on this module's solver

        return multi_input_inversion(model, C, trajs, dt=dt, t_pre=t_pre, t_post=t_post,
                                     accuracy=accuracy, tol=tol, max_nodes=max_nodes,
                                     mesh_every=mesh_every)  # fmt: skip
    A, B, _ = linear_system(model, output if isinstance(output, str) else "joint")
    Cx = np.hstack([C, np.zeros_like(C)])
    lin = stable_inversion(A, B, Cx, trajs[0], dt=dt, t_pre=t_pre, t_post=t_post,
                           accuracy=accuracy)  # fmt: skip
    drv = _Driven(model, C, trajs)
    nq = drv.nq
    t = lin.t
    Y = drv.y(t)
    eta0 = (lin.x[:, :nq] - (drv.Cp @ Y[0]).T) @ drv.N
    etad0 = (lin.x[:, nq:] - (drv.Cp @ Y[1]).T) @ drv.N
    guess = np.vstack([eta0.T, etad0.T])
    res = solve_driven(drv, t, guess, tol=tol, max_nodes=max_nodes, mesh_every=mesh_every)
    x, u = trajectory_of(drv, t, res.sol(t))
    return NonlinearInversion(
        t=t, x=x, u=u, y=Y[0].T, converged=True, iterations=int(res.niter),
        residual=float(np.max(res.rms_residuals)), nodes=int(res.x.size),
        message=str(res.message), linear=lin,
        correction=float(np.max(np.abs(u[:, 0] - lin.u))),
        initial_residual=grid_residual(drv, t, guess),
    )  # fmt: skip


def solve_driven(drv: _Driven, t: np.ndarray, guess: np.ndarray, *, tol: float,
                 max_nodes: int, mesh_every: int) -> Any:  # fmt: skip
    """Newton's method (collocation, `solve_bvp`) on the zero dynamics of `drv` over the grid
    `t` from `guess` `(2k, T)`, with the linearized boundary conditions at the rest points of
    `y_d(t[0])` and `y_d(t[-1])`. Raises `ParameterError` for non-hyperbolic zero dynamics,
    `NumericalError` when Newton's method fails."""
    k = drv.k
    t_a, t_b = float(t[0]), float(t[-1])
    rest_a = drv.rest(t_a, guess[:k, 0])
    rest_b = drv.rest(t_b, guess[:k, -1])
    z_a = np.concatenate([rest_a, np.zeros(k)])
    z_b = np.concatenate([rest_b, np.zeros(k)])
    J_a, J_b = drv.jacobian(t_a, rest_a), drv.jacobian(t_b, rest_b)
    W_a = _boundary_rows(J_a, "unstable")  # start on the unstable manifold
    W_b = _boundary_rows(J_b, "stable")  # end on the stable manifold
    if W_a.shape[0] + W_b.shape[0] != 2 * k:
        raise ParameterError(
            f"the zero dynamics are not hyperbolic at rest ({W_a.shape[0]} stable and "
            f"{W_b.shape[0]} unstable directions of {2 * k}): no bounded stable inverse"
        )

    def bc(za, zb):
        return np.concatenate([W_a @ (za - z_a), W_b @ (zb - z_b)])

    def bc_jac(za, zb):
        n = 2 * k
        dza = np.vstack([W_a, np.zeros((W_b.shape[0], n))])
        dzb = np.vstack([np.zeros((W_a.shape[0], n)), W_b])
        return dza, dzb

    idx = np.unique(np.r_[np.arange(0, t.size, max(1, mesh_every)), t.size - 1])
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            res = integrate.solve_bvp(
                drv.rhs,
                bc,
                t[idx],
                guess[:, idx],
                fun_jac=drv.rhs_jacobian,
                bc_jac=bc_jac,
                tol=tol,
                max_nodes=max_nodes,
                bc_tol=1e-10,
            )
    except np.linalg.LinAlgError as exc:
        # A diverging iterate reaches states where C M^-1 B is singular (or overflows).
        raise NumericalError(
            "nonlinear stable inversion did not converge: the Newton iterate diverged "
            f"from the linear inverse ({exc}); try a slower or smaller move"
        ) from exc
    if not res.success:
        raise NumericalError(
            f"nonlinear stable inversion did not converge: {res.message} "
            f"({res.niter} iterations, {res.x.size} nodes)"
        )
    return res


def trajectory_of(drv: _Driven, t: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`x` `(T, nx)` and `u` `(T, nu)` of the zero-dynamics solution `Z` `(2k, T)`."""
    k, nq = drv.k, drv.nq
    Y = drv.y(t)
    x = np.empty((t.size, 2 * nq))
    u = np.empty((t.size, drv.m))
    for j in range(t.size):
        q, qd, _, uj = drv.solve(t[j], Z[:k, j], Z[k:, j], Y[:, :, j])
        x[j, :nq], x[j, nq:], u[j] = q, qd, uj
    return x, u


def grid_residual(drv: _Driven, t: np.ndarray, Z: np.ndarray) -> float:
    """How far the grid values `Z` `(2k, T)` are from solving `drv`'s zero dynamics: the
    largest `|z' - f(t, z)| / (1 + |f(t, z)|)` at the interval midpoints, `z` the cubic
    spline through `Z` (the measure `solve_bvp` uses for its collocation residual)."""
    spline = interpolate.make_interp_spline(t, Z, k=3, axis=1)
    tm = 0.5 * (t[1:] + t[:-1])
    f = drv.rhs(tm, spline(tm))
    return float(np.max(np.abs(spline(tm, 1) - f) / (1.0 + np.abs(f))))
