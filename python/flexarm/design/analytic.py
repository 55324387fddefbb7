"""Closed-form results for the uniform Euler-Bernoulli beam (reference values for tests).

Uniform `rho` (kg/m), `EI` (N m^2), length `L` (m): `omega_i = (beta_i L)^2
sqrt(EI / (rho L^4))` rad/s. Clamped-free: `1 + cos(bL) cosh(bL) = 0`; pinned-free (the
hub-pinned case with zero hub inertia): `tan(bL) = tanh(bL)` (excluding the rigid root 0).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "clamped_free_beta_l",
    "clamped_free_shape",
    "clamped_free_sigma",
    "pinned_free_beta_l",
    "uniform_frequencies",
]


def clamped_free_beta_l(n: int) -> np.ndarray:
    """(n,) roots `beta_i L` of `1 + cos x cosh x = 0` (1.8751..., 4.6941..., ...)."""

    def f(x: float) -> float:
        return np.cos(x) + 1.0 / np.cosh(x)  # same roots, bounded

    return np.array(
        [
            brentq(
                f,
                (i + 0.5) * np.pi - 0.5,
                (i + 0.5) * np.pi + 0.5,
                xtol=1e-15,
                rtol=4 * np.finfo(float).eps,
            )
            for i in range(n)
        ]
    )


def pinned_free_beta_l(n: int) -> np.ndarray:
    """(n,) positive roots `beta_i L` of `tan x = tanh x` (3.9266..., 7.0686..., ...)."""

    def f(x: float) -> float:
        return np.sin(x) * np.cosh(x) - np.cos(x) * np.sinh(x)

    return np.array(
        [
            brentq(
                lambda x: f(x) / np.cosh(x),
                (i + 1.25) * np.pi - 0.3,
                (i + 1.25) * np.pi + 0.3,
                xtol=1e-15,
                rtol=4 * np.finfo(float).eps,
            )
            for i in range(n)
        ]
    )


def uniform_frequencies(beta_l: np.ndarray, length: float, rho: float, ei: float) -> np.ndarray:
    """Angular frequencies `(beta L)^2 sqrt(EI / (rho L^4))`, rad/s."""
    return np.asarray(beta_l) ** 2 * np.sqrt(ei / (rho * length**4))


def clamped_free_sigma(beta_l: float) -> float:
    """`sigma = (cosh bL + cos bL) / (sinh bL + sin bL)` of the clamped-free shape."""
    return (np.cosh(beta_l) + np.cos(beta_l)) / (np.sinh(beta_l) + np.sin(beta_l))


def clamped_free_shape(
    x: np.ndarray, length: float, beta_l: float, derivative: int = 0
) -> np.ndarray:
    """Clamped-free mode `phi(x) = cosh bx - cos bx - sigma (sinh bx - sin bx)` (or its
    `derivative`-th x-derivative, 0..3), normalized so `int_0^L phi^2 dx = L` and
    `phi(L) = 2 (-1)^(i+1)`. Written with decaying exponentials to stay accurate for high modes.
    """
    b = beta_l / length
    bx = b * np.asarray(x, dtype=float)
    sig = clamped_free_sigma(beta_l)
    # cosh - sigma sinh = ((1 - sigma) e^{bx} + (1 + sigma) e^{-bx}) / 2
    ep, em = np.exp(bx), np.exp(-bx)
    hyper = [0.5 * ((1 - sig) * ep + (1 + sig) * em), 0.5 * ((1 - sig) * ep - (1 + sig) * em)]
    trig = [-np.cos(bx) + sig * np.sin(bx), np.sin(bx) + sig * np.cos(bx)]
    d = derivative
    # d/dx of hyperbolic pair alternates; trig pair: (-cos + s sin)' = b (sin + s cos),
    # (sin + s cos)' = b (cos - s sin) = -b (-cos + s sin)
    h = hyper[d % 2]
    tr = trig[d % 2] * (-1.0 if d in (2, 3) else 1.0)
    return b**d * (h + tr)
