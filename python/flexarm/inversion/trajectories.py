"""Desired output trajectories for inversion: piecewise polynomials with exact derivatives.

A stable inverse of an output of relative degree `r` needs `y_d` with `r` continuous
derivatives (the input is `u = (y_d^(r) - C A^r x) / (C A^(r-1) B)`): `check_smoothness`
rejects a trajectory whose derivative of order `<= r` jumps at a break point. Piecewise
polynomials are also what the linear inversion integrates in closed form (a polynomial
particular solution plus a matrix exponential per piece), so the inverse is exact to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import comb

import numpy as np
from numpy.polynomial import polynomial as P

from ..errors import ParameterError

__all__ = ["PiecewisePolynomial", "RestToRest", "check_smoothness"]


class PiecewisePolynomial:
    """`y(t)` equal to `polys[i](t - breaks[i])` on `[breaks[i], breaks[i + 1])`, held at the
    first piece's value at `breaks[0]` before and continued by the last polynomial after
    `breaks[-1]` (make the last one constant for a trajectory that ends at rest).

    `breaks` `(k + 1,)` increasing (s); `polys` `k + 1` coefficient arrays in increasing
    powers of the local time `t - breaks[i]` (output units / s^j): the last covers
    `[breaks[-1], inf)`. Before `breaks[0]` the value of the first polynomial at its start is
    held (derivatives 0), so the first piece should start at rest.
    """

    def __init__(self, breaks: Sequence[float], polys: Sequence[Sequence[float]]) -> None:
        b = np.asarray(breaks, dtype=float).reshape(-1)
        if b.size < 1 or not np.all(np.isfinite(b)) or np.any(np.diff(b) <= 0):
            raise ParameterError(f"breaks = {list(b)} is invalid: expected increasing finite times")
        if len(polys) != b.size:
            raise ParameterError(
                f"polys has {len(polys)} pieces: expected one per break ({b.size})"
            )
        self.breaks = b
        self.polys = [np.atleast_1d(np.asarray(c, dtype=float)) for c in polys]
        for i, c in enumerate(self.polys):
            if not np.all(np.isfinite(c)):
                raise ParameterError(f"polys[{i}] = {c} is invalid: expected finite coefficients")

    @property
    def start(self) -> float:
        """Start of the motion (s)."""
        return float(self.breaks[0])

    @property
    def end(self) -> float:
        """Last break (s): from here on the last polynomial holds."""
        return float(self.breaks[-1])

    def pieces(self) -> list[tuple[float, float, np.ndarray]]:
        """`(t_from, t_to, coefficients in t - t_from)` covering `(-inf, inf)`; the first has
        `t_from = -inf` and the constant value at `breaks[0]`."""
        y0 = float(P.polyval(0.0, self.polys[0]))
        out = [(-np.inf, float(self.breaks[0]), np.array([y0]))]
        ends = list(self.breaks[1:]) + [np.inf]
        for i, c in enumerate(self.polys):
            out.append((float(self.breaks[i]), float(ends[i]), c))
        return out

    def derivatives(self, t, order: int) -> np.ndarray:
        """`(order + 1, len(t))`: `y, y', .., y^(order)` at the times `t` (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((order + 1, t.size))
        for t_from, t_to, c in self.pieces():
            sel = (t >= t_from) & (t < t_to)
            if not np.any(sel):
                continue
            tau = t[sel] - (0.0 if np.isinf(t_from) else t_from)
            d = c
            for k in range(order + 1):
                out[k, sel] = P.polyval(tau, d) if d.size else 0.0
                d = P.polyder(d) if d.size > 1 else np.zeros(1)
        return out

    def __call__(self, t) -> np.ndarray:
        return self.derivatives(t, 0)[0]

    def jumps(self, order: int) -> np.ndarray:
        """`(n_breaks, order + 1)`: the jump of `y^(k)` across each break (output units/s^k)."""
        pieces = self.pieces()
        out = np.zeros((len(self.breaks), order + 1))
        for i in range(len(self.breaks)):
            t_from, t_to, left = pieces[i]
            _, _, right = pieces[i + 1]
            tau = t_to - (0.0 if np.isinf(t_from) else t_from)
            dl, dr = left, right
            for k in range(order + 1):
                out[i, k] = P.polyval(0.0, dr) - P.polyval(tau, dl)
                dl = P.polyder(dl) if dl.size > 1 else np.zeros(1)
                dr = P.polyder(dr) if dr.size > 1 else np.zeros(1)
        return out

    def scale(self) -> float:
        """A size of the trajectory for relative tolerances: its largest change of value."""
        t = np.linspace(self.start, self.end, 201)
        y = self(t)
        return max(float(np.ptp(y)), float(np.max(np.abs(y))), 1e-300)


def _rest_to_rest_poly(smoothness: int) -> np.ndarray:
    """The polynomial `s(tau)` of degree `2 k + 1` on `[0, 1]` with `s(0) = 0`, `s(1) = 1` and
    derivatives `1..k` zero at both ends (`k = 2`: `10 tau^3 - 15 tau^4 + 6 tau^5`)."""
    k = smoothness
    # s'(tau) = c tau^k (1 - tau)^k, normalised so that s(1) = 1.
    coeff = np.zeros(2 * k + 2)
    for j in range(k + 1):
        coeff[k + j + 1] = comb(k, j) * (-1) ** j / (k + j + 1)
    return coeff / coeff.sum()


class RestToRest(PiecewisePolynomial):
    """Rest-to-rest move from `y0` to `y1` over `[t0, t0 + duration]` (output units, s):
    `y = y0 + (y1 - y0) s((t - t0) / duration)` with the polynomial `s` of degree
    `2 smoothness + 1` whose derivatives `1..smoothness` vanish at both ends, so `y` has
    `smoothness` continuous derivatives everywhere (`smoothness = 2`: the quintic of
    `flexarm.references.quintic`, enough for relative degree 2; `1`: the cubic, whose
    acceleration jumps)."""

    def __init__(
        self, y0: float, y1: float, duration: float, t0: float = 0.0, smoothness: int = 3
    ) -> None:
        if not (np.isfinite(duration) and duration > 0):
            raise ParameterError(f"duration = {duration} is invalid: expected a number > 0 (s)")
        if int(smoothness) != smoothness or smoothness < 1:
            raise ParameterError(f"smoothness = {smoothness} is invalid: expected an integer >= 1")
        self.y0, self.y1, self.duration, self.t0 = float(y0), float(y1), float(duration), float(t0)
        self.smoothness = int(smoothness)
        s = _rest_to_rest_poly(self.smoothness)
        powers = np.arange(s.size)
        local = (self.y1 - self.y0) * s / self.duration**powers
        local[0] += self.y0
        super().__init__([self.t0, self.t0 + self.duration], [local, [self.y1]])

    def reference(self):
        """The same move as a native `flexarm.references.Reference` (quintic only)."""
        from .. import references

        if self.smoothness != 2:
            raise ParameterError(
                f"smoothness = {self.smoothness} has no native reference: expected 2 (quintic)"
            )
        return references.quintic([self.y0], [self.y1], self.duration, t0=self.t0)


def check_smoothness(trajectory: PiecewisePolynomial, relative_degree: int) -> None:
    """`ParameterError` if a derivative of order `<= relative_degree` of `trajectory` jumps at
    a break (relative to the trajectory's size over its duration): the inverse would need an
    impulsive (or discontinuous) input."""
    r = int(relative_degree)
    jumps = trajectory.jumps(r)
    span = max(trajectory.end - trajectory.start, 1e-12)
    size = trajectory.scale()
    for i, tb in enumerate(trajectory.breaks):
        for k in range(r + 1):
            ref = size / span**k
            if abs(jumps[i, k]) > 1e-9 * ref:
                names = {0: "value", 1: "velocity", 2: "acceleration", 3: "jerk"}
                what = names.get(k, f"derivative of order {k}")
                raise ParameterError(
                    f"trajectory is not smooth enough: its {what} jumps by {jumps[i, k]:.3g} at "
                    f"t = {tb:g} s; an output of relative degree {r} needs {r} continuous "
                    f"derivatives (e.g. RestToRest(..., smoothness={max(r, 2)}))"
                )
