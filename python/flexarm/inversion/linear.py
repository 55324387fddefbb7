"""Linear stable inversion (Bayo 1987; Devasia, Chen and Paden 1996) of a SISO output.

In the normal form of `x' = A x + B u`, `y = C x` with relative degree `r`
(`flexarm.analysis.normal_form`), `xi = [y, .., y^(r-1)]` is fixed by `y_d` and the internal
state obeys `eta' = A_zd eta + A_eta_xi xi_d(t)`, the zero dynamics driven by the trajectory;
the input is `u = (y_d^(r) - A_z[r-1] z) / (C A^(r-1) B)`. For a non-minimum-phase output
(`A_zd` has eigenvalues, the transmission zeros, in the right half plane) integrating `eta`
forward from rest grows without bound: the causal inverse diverges. The stable inverse splits
`A_zd` by an ordered real Schur form and a Sylvester equation into its stable and unstable
parts, integrates the stable part forward from the rest state at `t = -inf` and the unstable
part backward from the rest state at `t = +inf`: the result is bounded, starts before the
motion (pre-actuation, decaying like `exp(sigma t)` for `t -> -inf`, `sigma` the smallest
unstable zero) and settles after it (post-actuation, at the rate of the stable zeros).

For a piecewise-polynomial `y_d` both parts are integrated in closed form: on each piece a
polynomial particular solution `w_p = -sum_j R^-(j+1) g^(j)` plus `expm(R (t - t_k)) c_k`;
every matrix exponential is of a decaying direction, so the result is exact to rounding. A
finite window `[-T_pre, T + T_post]` truncates the tails: `pre_actuation_error(T_pre)` is the
distance of `x_d(-T_pre)` from rest, `required_window(accuracy)` the shortest window that
keeps both ends within `accuracy`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as P
from scipy import linalg

from ..analysis import linearize, normal_form, transmission_zeros
from ..errors import ParameterError
from .trajectories import PiecewisePolynomial, check_smoothness

__all__ = [
    "LinearInversion",
    "causal_inversion",
    "linear_system",
    "preview_inversion",
    "stable_inversion",
]


def linear_system(model, output: str, x_eq=None, u_eq=0.0):
    """`(A, B, C)` of `model` linearized at `x_eq` (rest at zero by default) with the SISO
    output `output` (a model output name, `"tip_angle"`, `"point:0.5"`, ...)."""
    x_eq = np.zeros(model.nx) if x_eq is None else np.asarray(x_eq, dtype=float)
    sys = linearize(model, x_eq, u_eq, outputs=[output])
    return np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)


@dataclass
class _Split:
    """The zero dynamics in decoupled stable/unstable coordinates `w = [w_s, w_u]`:
    `eta = E w`, `w' = diag(R_s, R_u) w + F xi`."""

    R_s: np.ndarray
    R_u: np.ndarray
    F: np.ndarray
    E: np.ndarray

    @property
    def n_s(self) -> int:
        return self.R_s.shape[0]


def _split(A_zd: np.ndarray, A_eta_xi: np.ndarray) -> _Split:
    R, U, n_s = linalg.schur(A_zd, output="real", sort="lhp")
    R11, R12, R22 = R[:n_s, :n_s], R[:n_s, n_s:], R[n_s:, n_s:]
    X = linalg.solve_sylvester(R11, -R22, -R12) if R12.size else np.zeros_like(R12)
    k = A_zd.shape[0]
    S = np.eye(k)
    S[:n_s, n_s:] = X
    S_inv = np.eye(k)
    S_inv[:n_s, n_s:] = -X
    return _Split(R11, R22, S_inv @ U.T @ A_eta_xi, U @ S)


def _particular(R: np.ndarray, F: np.ndarray, D: np.ndarray, r: int, powers=None) -> np.ndarray:
    """`w_p (k, npts)` of `w' = R w + F xi(t)`, `xi = D[:r]`, from the derivative table `D`
    `(m + 1, npts)` of `y` (exact when `y^(m + 1) = 0`); `powers[j] = R^-(j+1)`."""
    k = R.shape[0]
    out = np.zeros((k, D.shape[1]))
    if k == 0:
        return out
    m = D.shape[0] - 1
    if powers is None:
        powers = _inverse_powers(R, m - r + 2)
    for j in range(m - r + 2):
        g = np.zeros((k, D.shape[1]))
        for i in range(r):
            if i + j <= m:
                g += np.outer(F[:, i], D[i + j])
        out -= powers[j] @ g
    return out


def _inverse_powers(R: np.ndarray, n: int) -> list[np.ndarray]:
    R_inv = np.linalg.inv(R)
    out = [R_inv]
    for _ in range(n - 1):
        out.append(R_inv @ out[-1])
    return out


class _Exp:
    """`expm(R tau) c` for many `tau`, by the eigendecomposition of `R` (the zeros of a
    flexible link are simple; a defective `R` falls back to `expm`)."""

    def __init__(self, R: np.ndarray) -> None:
        self.R = R
        self.lam, self.V = np.linalg.eig(R) if R.size else (np.zeros(0), np.zeros((0, 0)))
        self.defective = bool(R.size) and np.linalg.cond(self.V) > 1e8

    def __call__(self, t: np.ndarray, t0: float, c: np.ndarray) -> np.ndarray:
        if self.defective:
            return np.stack([linalg.expm(self.R * (ti - t0)) @ c for ti in t], axis=1)
        a = np.linalg.solve(self.V, c.astype(complex))
        with np.errstate(over="ignore", invalid="ignore"):
            out = self.V @ (np.exp(np.outer(self.lam, t - t0)) * a[:, None])
        return out.real


@dataclass
class LinearInversion:
    """A stable (or causal / preview) inverse of a SISO linear output.

    - `t` `(T,)` (s) on `[-t_pre, T_end + t_post]`; `x` `(T, n)` the desired states; `u`
      `(T,)` the feedforward input (N m); `y` `(T,)` the desired output.
    - `zeros` the transmission zeros (rad/s, `flexarm.analysis.transmission_zeros`);
      `decay_rate` the smallest positive real part among them (rad/s): the rate at which
      the pre-actuation decays for `t -> -inf`.
    - `relative_degree`, `t_pre`, `t_post` (s), `x_start`, `x_end`: the rest states at
      `-inf` and `+inf`; `pre_error`, `post_error`: `||x(-t_pre) - x_start||_inf` and
      `||x(T_end + t_post) - x_end||_inf` relative to `max |x|`.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    zeros: np.ndarray
    decay_rate: float
    relative_degree: int
    t_pre: float
    t_post: float
    x_start: np.ndarray
    x_end: np.ndarray
    pre_error: float
    post_error: float
    kind: str = "stable"
    _eval: object = field(default=None, repr=False)

    def state_at(self, t) -> np.ndarray:
        """`x_d` at any times `t` (s), `(len(t), n)`, from the closed form."""
        return self._eval(np.atleast_1d(np.asarray(t, dtype=float)))[0]

    def input_at(self, t) -> np.ndarray:
        """`u_ff` at any times `t` (s), `(len(t),)`, from the closed form."""
        return self._eval(np.atleast_1d(np.asarray(t, dtype=float)))[1]

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


class _Inverter:
    """The closed-form pieces shared by the stable, causal and preview inverses."""

    def __init__(self, A, B, C, trajectory: PiecewisePolynomial, hyperbolic_tol: float) -> None:
        A, B, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C))
        if B.shape[1] != 1 or C.shape[0] != 1:
            raise ParameterError(
                f"stable inversion is for one input and one output: B has {B.shape[1]} "
                f"columns, C {C.shape[0]} rows"
            )
        nf = normal_form(A, B, C)
        self.r = int(nf.orders[0])
        check_smoothness(trajectory, self.r)
        self.zeros = transmission_zeros(A, B, C)
        scale = max(1.0, float(np.abs(self.zeros).max(initial=0.0)))
        on_axis = self.zeros[np.abs(self.zeros.real) <= hyperbolic_tol * scale]
        if on_axis.size:
            raise ParameterError(
                f"output has zeros on the imaginary axis ({on_axis[0]:.6g} rad/s, "
                f"{on_axis.size} in all): the zero dynamics are not hyperbolic, so neither a "
                "causal nor a stable inverse is bounded. An output at exactly the critical "
                "alpha (flexarm.analysis.critical_alpha), or an undamped collocated/minimum-"
                "phase point output, is such a case: move alpha off the critical value or add "
                "damping"
            )
        unstable = self.zeros[self.zeros.real > 0]
        self.decay_rate = float(unstable.real.min()) if unstable.size else np.inf
        self.nf = nf
        self.sp = _split(nf.A_zd, nf.A_eta_xi)
        self.traj = trajectory
        self.b = float(nf.decoupling_matrix.reshape(-1)[0])
        self.deg = max(len(c) - 1 for _, _, c in trajectory.pieces())
        n_pow = self.deg + 2
        self._powers = {
            "s": _inverse_powers(self.sp.R_s, n_pow) if self.sp.n_s else [],
            "u": _inverse_powers(self.sp.R_u, n_pow) if self.sp.R_u.size else [],
        }
        self._exps = {"s": _Exp(self.sp.R_s), "u": _Exp(self.sp.R_u)}
        self._plans: dict = {}
        m = self.deg + self.r
        self._pieces = []
        for t_from, t_to, c in trajectory.pieces():
            ders = [c]
            for _ in range(m):
                ders.append(P.polyder(ders[-1]) if ders[-1].size > 1 else np.zeros(1))
            self._pieces.append((t_from, t_to, ders))

    def table(self, t: np.ndarray) -> np.ndarray:
        """`(m + 1, len(t))`: `y_d` and its derivatives up to `deg + r` at the times `t`."""
        out = np.zeros((self.deg + self.r + 1, t.size))
        for t_from, t_to, ders in self._pieces:
            sel = (t >= t_from) & (t < t_to)
            if np.any(sel):
                out[:, sel] = self._ptable(ders, t[sel] - (0.0 if np.isinf(t_from) else t_from))
        return out

    def _ptable(self, c, tau: np.ndarray) -> np.ndarray:
        """Derivative table `(m + 1, len(tau))` of one piece's polynomial at local times
        (`c` the piece's list of derivative coefficients, see `_pieces`)."""
        out = np.empty((len(c), tau.size))
        for k, d in enumerate(c):
            out[k] = np.polynomial.polynomial.polyval(tau, d)
        return out

    def _part(self, part: str):
        sp = self.sp
        if part == "s":
            return sp.R_s, sp.F[: sp.n_s]
        return sp.R_u, sp.F[sp.n_s :]

    def _plan(self, part: str, forward: bool):
        """Per piece `(t_from, t_to, c, anchor, k0)`: on the piece the part is
        `w_p(t) + expm(R (t - anchor)) k0` (`k0 = None` on the piece reaching +-inf, where it
        is the particular solution, the rest). Cached: it depends only on the trajectory."""
        key = (part, forward)
        if key in self._plans:
            return self._plans[key]
        R, F = self._part(part)
        r = self.r
        powers = self._powers[part]
        expm_ = self._exps[part]

        def wp(c, tau):
            return _particular(R, F, self._ptable(c, np.atleast_1d(tau)), r, powers)[:, 0]

        pieces = self._pieces
        plan = []
        carry = None
        for t_from, t_to, c in pieces if forward else pieces[::-1]:
            origin = 0.0 if np.isinf(t_from) else t_from
            edge = t_to if forward else t_from
            if carry is None:
                plan.append((t_from, t_to, c, origin, None))
                carry = wp(c, edge - origin)
                continue
            anchor = t_from if forward else t_to
            k0 = carry - wp(c, anchor - origin)
            plan.append((t_from, t_to, c, origin, (anchor, k0)))
            if np.isfinite(edge):
                carry = wp(c, edge - origin) + expm_(np.array([edge]), anchor, k0)[:, 0]
        self._plans[key] = plan
        return plan

    def _sweep(self, part: str, t: np.ndarray, forward: bool) -> np.ndarray:
        """One part of the zero dynamics on the times `t`, integrated piece by piece
        forward from rest at `-inf` or backward from rest at `+inf` (closed form)."""
        R, F = self._part(part)
        out = np.zeros((R.shape[0], t.size))
        if R.shape[0] == 0:
            return out
        for t_from, t_to, c, origin, hom in self._plan(part, forward):
            sel = (t >= t_from) & (t < t_to)
            if not np.any(sel):
                continue
            ts = t[sel]
            val = _particular(R, F, self._ptable(c, ts - origin), self.r, self._powers[part])
            if hom is not None:
                with np.errstate(over="ignore", invalid="ignore"):
                    val = val + self._exps[part](ts, hom[0], hom[1])
            out[:, sel] = val
        return out

    def _w_s(self, t: np.ndarray) -> np.ndarray:
        return self._sweep("s", t, forward=True)

    def _w_u(self, t: np.ndarray, forward: bool = False) -> np.ndarray:
        return self._sweep("u", t, forward=forward)

    def evaluate(self, t: np.ndarray, w_u: np.ndarray | None = None):
        """`(x (T, n), u (T,), y (T,))` at the times `t` from both parts."""
        D = self.table(t)
        w_s = self._w_s(t)
        w_u = self._w_u(t) if w_u is None else w_u
        eta = self.sp.E @ np.vstack([w_s, w_u])
        z = np.vstack([D[: self.r], eta])
        x = (self.nf.T_inv @ z).T
        u = (D[self.r] - self.nf.A_z[self.r - 1] @ z) / self.b
        return x, u, D[0]

    def rest(self, at_end: bool) -> np.ndarray:
        t = np.array([self.traj.end + 1.0 if at_end else self.traj.start - 1.0])
        D = self.table(t)
        eta = self.sp.E @ np.vstack(
            [_particular(self.sp.R_s, self.sp.F[: self.sp.n_s], D, self.r),
             _particular(self.sp.R_u, self.sp.F[self.sp.n_s :], D, self.r)]
        )  # fmt: skip
        return (self.nf.T_inv @ np.vstack([D[: self.r], eta]))[:, 0]


def _grid(t_a: float, t_b: float, dt: float) -> np.ndarray:
    n = int(np.ceil((t_b - t_a) / dt - 1e-9)) + 1
    return t_a + dt * np.arange(n)


def _tail_error(inv: _Inverter, times: np.ndarray, at_end: bool, size: float) -> np.ndarray:
    rest = inv.rest(at_end)
    x, _, _ = inv.evaluate(times)
    return np.max(np.abs(x - rest[None, :]), axis=1) / size


def _required(inv: _Inverter, accuracy: float, at_end: bool, size: float) -> float:
    """Shortest tail (s) beyond which the state stays within `accuracy` of rest."""
    rates = np.abs(inv.zeros.real[inv.zeros.real != 0])
    slowest = float(rates.min()) if rates.size else 1.0
    horizon = (np.log(1.0 / accuracy) + 20.0) / slowest
    tau = np.linspace(0.0, horizon, 4001)
    times = inv.traj.end + tau if at_end else inv.traj.start - tau
    err = _tail_error(inv, times, at_end, size)
    above = np.nonzero(err > accuracy)[0]
    return 0.0 if above.size == 0 else float(tau[min(above[-1] + 1, tau.size - 1)])


def stable_inversion(
    A,
    B,
    C,
    trajectory: PiecewisePolynomial,
    *,
    dt: float,
    t_pre: float | None = None,
    t_post: float | None = None,
    accuracy: float = 1e-8,
    hyperbolic_tol: float = 1e-6,
) -> LinearInversion:
    """The bounded (non-causal) inverse of `y = C x` for `y_d = trajectory` (deviation
    coordinates of a linearization, e.g. `linear_system(model, "tip_angle")`).

    **Parameters**

    - `A` `(n, n)`, `B` `(n, 1)`, `C` `(1, n)`: the linear model (SI units).
    - `trajectory`: a `PiecewisePolynomial` (e.g. `RestToRest`) with at least `r` continuous
      derivatives, `r` the relative degree (checked: `ParameterError` naming the jump).
    - `dt` (s): the output grid. `t_pre`, `t_post` (s): the window before the first and after
      the last break; `None` takes the shortest one for `accuracy`.
    - `accuracy`: largest allowed distance of the window's end states from rest, relative to
      `max |x_d|`. A given `t_pre` or `t_post` that is too short raises `ParameterError` with
      the required value.
    - `hyperbolic_tol`: zeros with `|Re z| <= hyperbolic_tol * max(1, |z|)` count as on the
      imaginary axis (`ParameterError`: e.g. an output at exactly the critical alpha).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt = {dt} is invalid: expected a number > 0 (s)")
    if not (np.isfinite(accuracy) and 0 < accuracy < 1):
        raise ParameterError(f"accuracy = {accuracy} is invalid: expected a number in (0, 1)")
    inv = _Inverter(A, B, C, trajectory, hyperbolic_tol)
    probe = _grid(trajectory.start - 0.05, trajectory.end + 0.05, dt)
    size = max(float(np.max(np.abs(inv.evaluate(probe)[0]))), 1e-300)
    need_pre = _required(inv, accuracy, False, size)
    need_post = _required(inv, accuracy, True, size)
    for name, given, need, what in (
        ("t_pre", t_pre, need_pre, "pre-actuation"),
        ("t_post", t_post, need_post, "post-actuation"),
    ):
        if given is not None and (not np.isfinite(given) or given < 0):
            raise ParameterError(f"{name} = {given} is invalid: expected a number >= 0 (s)")
        if given is not None and given < need:
            rate = inv.decay_rate if name == "t_pre" else None
            how = f"; it decays as exp({rate:.4g} t)" if rate is not None else ""
            raise ParameterError(
                f"{name} = {given} s is too short for accuracy {accuracy:g}: the {what} "
                f"needs {name} >= {need:.4g} s{how}"
            )
    t_pre = need_pre if t_pre is None else float(t_pre)
    t_post = need_post if t_post is None else float(t_post)
    t = _grid(trajectory.start - t_pre, trajectory.end + t_post, dt)
    x, u, y = inv.evaluate(t)
    x_start, x_end = inv.rest(False), inv.rest(True)
    return LinearInversion(
        t=t, x=x, u=u, y=y, zeros=inv.zeros, decay_rate=inv.decay_rate,
        relative_degree=inv.r, t_pre=t_pre, t_post=t_post, x_start=x_start, x_end=x_end,
        pre_error=float(np.max(np.abs(x[0] - x_start)) / size),
        post_error=float(np.max(np.abs(x[-1] - x_end)) / size),
        _eval=lambda tt: inv.evaluate(tt)[:2],
    )  # fmt: skip


def causal_inversion(A, B, C, trajectory: PiecewisePolynomial, *, dt: float, t_end: float):
    """The exact causal inverse: both parts of the zero dynamics integrated forward from
    rest. For a non-minimum-phase output its state grows like `exp(sigma t)` (`inf` once it
    overflows): the divergence stable inversion avoids. Grid `[start, t_end]` (s)."""
    inv = _Inverter(A, B, C, trajectory, 0.0)
    t = _grid(trajectory.start, t_end, dt)
    with np.errstate(over="ignore", invalid="ignore"):
        x, u, y = inv.evaluate(t, w_u=inv._w_u(t, forward=True))
    return LinearInversion(
        t=t, x=x, u=u, y=y, zeros=inv.zeros, decay_rate=inv.decay_rate, relative_degree=inv.r,
        t_pre=0.0, t_post=t_end - trajectory.end, x_start=inv.rest(False), x_end=inv.rest(True),
        pre_error=0.0, post_error=np.inf, kind="causal",
        _eval=lambda tt: inv.evaluate(tt, w_u=inv._w_u(tt, forward=True))[:2],
    )  # fmt: skip


def preview_inversion(
    A, B, C, trajectory: PiecewisePolynomial, *, preview: float, dt: float, t_post: float
) -> LinearInversion:
    """A causal inverse with a finite preview `preview` (s): at time `t` the unstable part is
    integrated backward over `[t, t + preview]` only, from the rest value of `y_d(t +
    preview)`. Exactly `w_u^p(t) = w_u(t) + expm(-R_u preview) (w_u^rest(t + preview) -
    w_u(t + preview))` in terms of the stable inverse `w_u`, so the error decays like
    `exp(-sigma preview)`. Acts from `start - preview` on."""
    if not (np.isfinite(preview) and preview > 0):
        raise ParameterError(f"preview = {preview} is invalid: expected a number > 0 (s)")
    inv = _Inverter(A, B, C, trajectory, 1e-6)
    sp = inv.sp
    R, F = sp.R_u, sp.F[sp.n_s :]
    decay = linalg.expm(-R * preview)

    def w_u(tt):
        ahead = tt + preview
        D = inv.table(ahead)
        D_rest = np.zeros_like(D)
        D_rest[0] = D[0]
        return inv._w_u(tt) + decay @ (_particular(R, F, D_rest, inv.r) - inv._w_u(ahead))

    t = _grid(trajectory.start - preview, trajectory.end + t_post, dt)
    x, u, y = inv.evaluate(t, w_u=w_u(t))
    return LinearInversion(
        t=t, x=x, u=u, y=y, zeros=inv.zeros, decay_rate=inv.decay_rate, relative_degree=inv.r,
        t_pre=preview, t_post=t_post, x_start=inv.rest(False), x_end=inv.rest(True),
        pre_error=0.0, post_error=0.0, kind="preview",
        _eval=lambda tt: inv.evaluate(tt, w_u=w_u(tt))[:2],
    )  # fmt: skip
