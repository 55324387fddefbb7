"""Output redefinition: the zeros of `point(alpha)` outputs and the critical `alpha`.

For a flexible link the output `y_alpha = theta + alpha w(L) / L` interpolates between the
joint angle (`alpha = 0`, collocated: zeros on the imaginary axis at the clamped-link
frequencies, or in the left half plane with damping), the tip angle (`alpha = 1`:
non-minimum phase, a real pair of zeros `+-z`) and the reflected tip (`alpha = -1`:
minimum phase). Between them there is a critical `alpha_c` where the first zeros leave the
imaginary axis (or the left half plane, with damping) for the right half plane: below it the
zero dynamics are (marginally) stable, above it they are not. `critical_alpha` finds
`alpha_c` by bisection on "has a zero with positive real part". How the zeros cross depends
on the model (a pair through the origin, or a collision on the imaginary axis into a complex
quadruple, as in lumped models and in the uniform flexible link, exact and assumed modes alike:
for the example link of `docs/design.md` the two lowest imaginary pairs meet near 35 rad/s at
alpha_c = 0.79901); the bisection does not depend on it.
Truncated assumed-mode models also have zeros that are artefacts of the truncation;
`zero_convergence` tells the converged zeros from the spurious ones by comparing models
with more and more modes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .linearize import linearize
from .zeros import transmission_zeros

__all__ = [
    "PointSweep",
    "ZeroConvergence",
    "critical_alpha",
    "output_point_sweep",
    "point_output_name",
    "point_zeros",
    "zero_convergence",
]


def point_output_name(alpha: float, link: int | None = None) -> str:
    """The output name of `point(alpha)` (of link `link` when the model has several)."""
    name = f"point:{float(alpha)!r}"
    return name if link is None else f"{name}:{int(link)}"


def point_zeros(model, x_eq, alpha: float, *, u_eq=0.0, link: int | None = None) -> np.ndarray:
    """Transmission zeros (rad/s) of the SISO output `point(alpha)` at `x_eq`, sorted by
    magnitude."""
    sys = linearize(model, x_eq, u_eq, outputs=[point_output_name(alpha, link)])
    z = np.asarray(transmission_zeros(sys), dtype=complex)
    return z[np.argsort(np.abs(z), kind="stable")]


def _unstable_margin(zeros: np.ndarray) -> float:
    """Largest real part, relative to the zeros' scale (0 for none)."""
    if zeros.size == 0:
        return -np.inf
    scale = max(1.0, float(np.abs(zeros).max()))
    return float(zeros.real.max()) / scale


@dataclass(frozen=True)
class PointSweep:
    """Zeros of `point(alpha)` along a sweep of `alpha`.

    alphas: (k,). zeros: k arrays (rad/s), each sorted by magnitude. max_real: (k,) largest
    real part (rad/s; -inf where there are no zeros). non_minimum_phase: (k,) bool.
    """

    alphas: np.ndarray
    zeros: tuple[np.ndarray, ...]
    max_real: np.ndarray
    non_minimum_phase: np.ndarray


def output_point_sweep(
    model, x_eq, alphas: Sequence[float], *, u_eq=0.0, link: int | None = None, tol: float = 1e-7
) -> PointSweep:
    """Zeros of `point(alpha)` for each `alpha` (in [-1, 1]). A zero counts as right half
    plane when its real part exceeds `tol` times the largest zero magnitude (the undamped
    joint-side zeros sit on the imaginary axis up to rounding)."""
    alphas = np.asarray(alphas, dtype=float)
    zs = tuple(point_zeros(model, x_eq, a, u_eq=u_eq, link=link) for a in alphas)
    max_real = np.array([z.real.max() if z.size else -np.inf for z in zs])
    nmp = np.array([_unstable_margin(z) > tol for z in zs])
    return PointSweep(alphas, zs, max_real, nmp)


def critical_alpha(
    model,
    x_eq,
    *,
    lo: float = 0.0,
    hi: float = 1.0,
    u_eq=0.0,
    link: int | None = None,
    xtol: float = 1e-10,
    tol: float = 1e-7,
) -> float:
    """The `alpha` in `[lo, hi]` where `point(alpha)` turns non-minimum phase, by
    bisection. `ValueError` unless `lo` is minimum phase (or marginal) and `hi` is not."""

    def nmp(a: float) -> bool:
        return _unstable_margin(point_zeros(model, x_eq, a, u_eq=u_eq, link=link)) > tol

    if nmp(lo):
        raise ValueError(f"point({lo}) is already non-minimum phase: no crossing in [{lo}, {hi}]")
    if not nmp(hi):
        raise ValueError(f"point({hi}) is minimum phase: no crossing in [{lo}, {hi}]")
    a, b = float(lo), float(hi)
    while b - a > xtol:
        mid = 0.5 * (a + b)
        if nmp(mid):
            b = mid
        else:
            a = mid
    return 0.5 * (a + b)


@dataclass(frozen=True)
class ZeroConvergence:
    """Zeros of one output for models of increasing mode count.

    n_modes: (k,) mode counts. zeros: k arrays (rad/s, sorted by magnitude). converged: zeros
    of the richest model that the next-richer-but-one model reproduces within `rtol`
    (relative); spurious: the others (truncation artefacts, e.g. complex quadruples of the tip
    output, which move as modes are added).
    """

    n_modes: np.ndarray
    zeros: tuple[np.ndarray, ...]
    converged: np.ndarray
    spurious: np.ndarray
    rtol: float


def _match(z: np.ndarray, reference: np.ndarray, rtol: float) -> np.ndarray:
    if reference.size == 0:
        return np.zeros(z.shape, bool)
    dist = np.abs(z[:, None] - reference[None, :]).min(axis=1)
    return dist <= rtol * np.maximum(np.abs(z), 1.0)


def zero_convergence(
    build: Callable[[int], object],
    x_eq: Callable[[object], np.ndarray] | np.ndarray,
    output: str,
    n_modes: Sequence[int],
    *,
    u_eq=0.0,
    rtol: float = 1e-2,
) -> ZeroConvergence:
    """Zeros of `output` for `build(n)` with each `n` in `n_modes` (ascending, at least
    two). `x_eq` is a state or a function of the model (the state size grows with `n`).
    A zero of the richest model is converged when the previous model has a zero within
    `rtol` (relative) of it."""
    ns = np.asarray(sorted(int(n) for n in n_modes))
    if ns.size < 2:
        raise ValueError("zero_convergence needs at least two mode counts")
    zs = []
    for n in ns:
        model = build(int(n))
        x = x_eq(model) if callable(x_eq) else np.asarray(x_eq)
        sys = linearize(model, x, u_eq, outputs=[output])
        z = np.asarray(transmission_zeros(sys), dtype=complex)
        zs.append(z[np.argsort(np.abs(z), kind="stable")])
    last, previous = zs[-1], zs[-2]
    ok = _match(last, previous, rtol)
    return ZeroConvergence(ns, tuple(zs), last[ok], last[~ok], rtol)
