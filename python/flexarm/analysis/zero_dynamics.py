"""Zero dynamics of a mechanical model for an output linear in `q`.

Model `M(q) qdd + h(q, qd) = B(q) u` (nq coordinates, m inputs), output
`y = C_q (q - q_eq)` with `C_q` (m, nq) of full row rank (joint angles, theta1 + theta2,
`tip_angle`, `reflected_tip`, `point(alpha)` of a small-deflection model...).  Holding
`y = y' = y'' = 0` confines the motion to the manifold `q = q_eq + N eta` with `N`
(nq, nq - m) an orthonormal basis of `ker C_q`; on it the accelerations and the input that
keeps `y = 0` solve the saddle-point system

```
[[M, -B], [C_q, 0]] [qdd; u] = [-h; 0],
```

which is nonsingular iff the decoupling matrix `C_q M^-1 B` is (relative degree 2).  The zero
dynamics are `eta'' = N^T qdd =: f_zd(eta, eta')` (2 (nq - m) states).  Eliminating `u`
leaves the rows of the equations of motion that the input does not reach: for the Acrobot with
`y = theta1 - pi` that is the *unactuated first row* `M12 th2dd + h1 = 0` (seed slip 2:
the seed says the second row, whose torque is free), i.e.
`(8 + 4 cos th2) th2dd - 4 th2d^2 sin th2 - 80 sin th2 = 0`, linearized `12 th2dd = 80 th2`:
zeros `+-sqrt(80/12) = +-2.582` rad/s, non-minimum phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate, linalg, optimize

__all__ = ["MechanicalZeroDynamics", "zero_dynamics", "classify_zero_dynamics"]


def classify_zero_dynamics(eigenvalues, tol: float = 1e-6, *, scale: float = 1.0) -> str:
    """`"minimum-phase"` if every eigenvalue has `Re < -tol_s`, `"non-minimum-phase"` if
    some has `Re > tol_s`, else `"marginal"` (eigenvalues on the imaginary axis), with
    `tol_s = tol * max(1, scale, max |lambda|)` (rad/s); `scale` (rad/s) is the size of the
    system the eigenvalues come from (e.g. its largest pole magnitude), so that a repeated
    zero at the origin, which rounding splits into `+-sqrt(eps) scale`, counts as on the axis.
    An empty set (no zero dynamics) is minimum-phase. This is the local (linearized) verdict,
    the one flexarm gives for zero dynamics and transmission zeros alike (`flexarm analyze`
    uses it too)."""
    ev = np.asarray(eigenvalues, dtype=complex)
    if ev.size == 0:
        return "minimum-phase"
    tol_s = tol * max(1.0, float(scale), float(np.max(np.abs(ev))))
    re = ev.real
    if np.any(re > tol_s):
        return "non-minimum-phase"
    if np.all(re < -tol_s):
        return "minimum-phase"
    return "marginal"


def _sign_fix(N):
    for j in range(N.shape[1]):
        k = np.argmax(np.abs(N[:, j]))
        if N[k, j] < 0:
            N[:, j] = -N[:, j]
    return N


@dataclass
class MechanicalZeroDynamics:
    """The zero dynamics of `model` for `y = C_q (q - q_eq)`.

    **Attributes**

    - `model`: the mechanical model.
    - `q_eq`: `(nq,)` configuration where `y = 0`.
    - `C_q`: `(m, nq)` output map.
    - `N`: `(nq, k)` orthonormal basis of `ker C_q`; `eta` (k,) are coordinates on the manifold.
    """

    model: object
    q_eq: np.ndarray
    C_q: np.ndarray
    N: np.ndarray

    @property
    def n_eta(self) -> int:
        return self.N.shape[1]

    def q_of(self, eta) -> np.ndarray:
        """Configuration on the manifold, (nq,)."""
        return self.q_eq + self.N @ np.asarray(eta, dtype=float)

    def eta_of(self, q) -> np.ndarray:
        """Manifold coordinates of a configuration (its projection), (k,)."""
        return self.N.T @ (np.asarray(q, dtype=float) - self.q_eq)

    def solve(self, eta, etad):
        """Return `(qdd (nq,), u (m,))` that keep `y = 0` at `(eta, etad)`."""
        q = self.q_of(eta)
        qd = self.N @ np.asarray(etad, dtype=float)
        M = np.asarray(self.model.mass_matrix(q), dtype=float)
        B = np.asarray(self.model.input_matrix(q), dtype=float).reshape(self.model.nq, -1)
        h = np.asarray(self.model.bias(q, qd), dtype=float)
        m = self.C_q.shape[0]
        K = np.block([[M, -B], [self.C_q, np.zeros((m, B.shape[1]))]])
        sol = np.linalg.solve(K, np.concatenate([-h, np.zeros(m)]))
        return sol[: self.model.nq], sol[self.model.nq :]

    def vector_field(self, eta, etad) -> np.ndarray:
        """`f_zd(eta, etad) = eta''` (k,), rad/s^2."""
        qdd, _ = self.solve(eta, etad)
        return self.N.T @ qdd

    def input(self, eta, etad) -> np.ndarray:
        """The input (m,), N m, that holds the output at zero."""
        return self.solve(eta, etad)[1]

    def rhs(self, t, z) -> np.ndarray:
        """First-order form, `z = [eta, etad]` (2k,)."""
        k = self.n_eta
        return np.concatenate([z[k:], self.vector_field(z[:k], z[k:])])

    def simulate(
        self, eta0, etad0, t_span, *, t_eval=None, rtol=1e-10, atol=1e-12, method="DOP853",
        state_bound=1e6, max_evals=2_000_000, **kwargs,
    ):  # fmt: skip
        """Integrate the zero dynamics with `scipy.integrate.solve_ivp`.

        Returns the `OdeResult` with extra fields `eta` (T, k), `etad` (T, k),
        `q` (T, nq), `u` (T, m) (the input that keeps `y = 0`) and `outcome`: `"ok"`,
        `"diverged"` (a component of `(eta, etad)` passed `state_bound`, as rollouts flag
        it; the result stops there, `status == 1`), `"non_finite"` (the vector field
        overflowed) or `"step_failure"` (the solver failed, or took more than `max_evals`
        evaluations of the vector field). Unstable (non-minimum-phase) zero dynamics thus end
        with what was computed instead of integrating an exploding state for minutes.
        """
        z0 = np.concatenate([np.atleast_1d(eta0), np.atleast_1d(etad0)]).astype(float)
        user_events = kwargs.pop("events", None)
        events = [] if user_events is None else (
            [user_events] if callable(user_events) else list(user_events)
        )  # fmt: skip

        def beyond_bound(t, z):
            big = np.max(np.abs(z))
            return state_bound - big if np.isfinite(big) else -1.0

        beyond_bound.terminal = True
        beyond_bound.direction = -1
        evals = [0]
        last_good = [float(t_span[0])]

        def rhs(t, z):
            evals[0] += 1
            if evals[0] > max_evals:
                raise _Stop("step_failure", f"more than max_evals = {max_evals} evaluations")
            f = self.rhs(t, z)
            if not (np.isfinite(f).all() and np.isfinite(z).all()):
                raise _Stop("non_finite", f"the zero dynamics are not finite at t = {t:.6g} s")
            last_good[0] = max(last_good[0], float(t))
            return f

        def solve(span):
            return integrate.solve_ivp(
                rhs, span, z0, t_eval=None if t_eval is None else
                np.asarray(t_eval)[np.asarray(t_eval) <= span[1]],
                rtol=rtol, atol=atol, method=method, events=[*events, beyond_bound], **kwargs,
            )  # fmt: skip

        try:
            res = solve(t_span)
            outcome = "ok" if res.status == 0 else "step_failure"
            if res.status == 1 and res.t_events[-1].size:
                outcome = "diverged"
            elif res.status == 1:
                outcome = "ok"  # a terminal event of the caller's
        except _Stop as stop:
            # Integrate again to the last time the vector field was fine: the same steps, so
            # it stops short of the failure and returns what was computed.
            outcome = stop.outcome
            evals[0] = -(10**18)  # no budget for the second pass
            try:
                res = solve((t_span[0], last_good[0] * (1 - 1e-12)))
            except _Stop:
                res = integrate.solve_ivp(rhs, (t_span[0], t_span[0]), z0)
            res.message = stop.message
            res.status = -1
        res.outcome = outcome
        res.success = outcome == "ok"
        k = self.n_eta
        Z = res.y.T
        res.eta, res.etad = Z[:, :k], Z[:, k:]
        res.q = np.array([self.q_of(e) for e in res.eta])
        res.u = np.array([self.input(e, ed) for e, ed in zip(res.eta, res.etad, strict=True)])
        return res

    def equilibria(self, guesses=None, *, tol: float = 1e-10) -> list[np.ndarray]:
        """Rest points `f_zd(eta, 0) = 0` reached by `scipy.optimize.root` from each guess
        (default: `eta = 0`), de-duplicated (1e-8)."""
        guesses = [np.zeros(self.n_eta)] if guesses is None else [np.atleast_1d(g) for g in guesses]
        found: list[np.ndarray] = []
        zero = np.zeros(self.n_eta)
        for g0 in guesses:
            sol = optimize.root(
                lambda e: self.vector_field(e, zero),
                np.asarray(g0, float),
                method="hybr",
                options={"xtol": 1e-13},
            )
            if np.max(np.abs(self.vector_field(sol.x, zero)), initial=0.0) > tol:
                continue
            if not any(np.linalg.norm(sol.x - f) < 1e-8 for f in found):
                found.append(sol.x)
        return found

    def linearization(self, eta_eq=None, *, step: float = 1e-6) -> np.ndarray:
        """Jacobian (2k, 2k) of `[etad; f_zd]` at `(eta_eq, 0)` by central differences
        (error ~ step^2 |f'''| + eps |f| / step ~ 1e-10 relative)."""
        k = self.n_eta
        z0 = np.concatenate(
            [np.zeros(k) if eta_eq is None else np.atleast_1d(eta_eq), np.zeros(k)]
        ).astype(float)
        J = np.empty((2 * k, 2 * k))
        for j in range(2 * k):
            dz = np.zeros(2 * k)
            dz[j] = step
            J[:, j] = (self.rhs(0.0, z0 + dz) - self.rhs(0.0, z0 - dz)) / (2 * step)
        return J

    def eigenvalues(self, eta_eq=None) -> np.ndarray:
        """Eigenvalues (rad/s) of the linearized zero dynamics, sorted."""
        ev = np.linalg.eigvals(self.linearization(eta_eq)).astype(complex)
        return ev[np.lexsort((ev.imag, ev.real))]

    def verdict(self, eta_eq=None, tol: float = 1e-6) -> str:
        """Local verdict at the rest point, see `classify_zero_dynamics`."""
        return classify_zero_dynamics(self.eigenvalues(eta_eq), tol)


def zero_dynamics(
    model,
    x_eq,
    output,
    *,
    weights=None,
    linearity_tol: float = 1e-9,
    n_probe: int = 3,
    seed: int = 0,
) -> MechanicalZeroDynamics:
    """Build the zero dynamics for `y = C_q (q - q_eq)`.

    **Parameters**

    - `model`: duck-typed mechanical model.
    - `x_eq`: `(nx,)` or (nq,) point defining `q_eq` (velocities ignored).
    - `output`: an output name whose Jacobian is constant in `q` and zero in `qd` (checked at
      `n_probe` random states to `linearity_tol`), or an explicit (m, nq) matrix `C_q`.
    - `weights`: optional (m, ny) matrix applied to the named output (e.g. `[[1, 1]]` on
      `"joint"` for theta1 + theta2).

    Raises `ValueError` for a nonlinear named output, a rank-deficient `C_q`, a non-square
    output (m != nu) or a singular decoupling matrix `C_q M^-1 B` at `q_eq`.
    """
    nq = model.nq
    x_eq = np.asarray(x_eq, dtype=float).reshape(-1)
    q_eq = x_eq[:nq].copy()
    xfull = np.concatenate([q_eq, np.zeros(nq)])
    W = None if weights is None else np.atleast_2d(np.asarray(weights, dtype=float))
    if isinstance(output, str):

        def jac(xx):
            J = np.atleast_2d(np.asarray(model.output_jacobian(xx, output), dtype=float))
            return J if W is None else W @ J

        J0 = jac(xfull)
        rng = np.random.default_rng(seed)
        for _ in range(n_probe):
            xp = xfull + rng.standard_normal(model.nx)
            Jp = jac(xp)
            if np.max(np.abs(Jp - J0)) > linearity_tol * max(1.0, np.max(np.abs(J0))):
                raise ValueError(
                    f"output {output!r} is not linear in q (its Jacobian varies); "
                    "pass an explicit C_q to study the linearized output"
                )
        if np.max(np.abs(J0[:, nq:])) > linearity_tol * max(1.0, np.max(np.abs(J0))):
            raise ValueError(f"output {output!r} depends on the velocities")
        C_q = J0[:, :nq]
    else:
        C_q = np.atleast_2d(np.asarray(output, dtype=float))
        if W is not None:
            C_q = W @ C_q
    if C_q.shape[1] != nq:
        raise ValueError(f"C_q has {C_q.shape[1]} columns, expected nq={nq}")
    m = C_q.shape[0]
    if m != model.nu:
        raise ValueError(f"zero dynamics need as many outputs ({m}) as inputs ({model.nu})")
    if np.linalg.matrix_rank(C_q) < m:
        raise ValueError("C_q must have full row rank")
    M = np.asarray(model.mass_matrix(q_eq), dtype=float)
    B = np.asarray(model.input_matrix(q_eq), dtype=float).reshape(nq, -1)
    L = C_q @ np.linalg.solve(M, B)
    sv = np.linalg.svd(L, compute_uv=False)
    scale = np.linalg.norm(C_q, 2) * np.linalg.norm(np.linalg.solve(M, B), 2)
    if sv[-1] <= 1e-10 * scale:
        raise ValueError(
            "decoupling matrix C_q M^-1 B is singular: relative degree > 2, the "
            "zero-dynamics manifold is not {C_q (q - q_eq) = 0, C_q qd = 0}"
        )
    N = _sign_fix(linalg.null_space(C_q))
    return MechanicalZeroDynamics(model, q_eq, C_q, N)


class _Stop(Exception):
    """Ends an integration of the zero dynamics early with `outcome` ("non_finite",
    "step_failure")."""

    def __init__(self, outcome: str, message: str) -> None:
        super().__init__(message)
        self.outcome, self.message = outcome, message
