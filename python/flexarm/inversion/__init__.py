"""flexarm.inversion -- exact output tracking by stable (non-causal) inversion.

The tip of a flexible link is a non-minimum-phase output: its zero dynamics have a
right-half-plane zero (`+35.375 rad/s` for the example link of `docs/design.md`), so the
causal inverse, the input that makes the tip follow `y_d` exactly while integrating the
internal state forward, diverges. Its bounded inverse exists if it may start before the
motion (Bayo 1987; Devasia, Chen and Paden 1996; Kwon and Book 1994):

* `stable_inversion(A, B, C, trajectory, dt=...)`: the linear stable inverse, `u_ff(t)` and
  `x_d(t)` on `[-t_pre, T + t_post]`, exact for piecewise-polynomial `y_d`, with the
  pre-actuation time needed for an accuracy; `causal_inversion` (diverging) and
  `preview_inversion` (a finite preview window) for comparison. `linear_system(model,
  output)` linearizes a model.
* `nonlinear_stable_inversion(model, output, trajectory, ...)`: the nonlinear inverse, a
  Newton (collocation) solution of the driven zero dynamics with stable/unstable boundary
  conditions, started from the linear one; convergence reported. One input (the flexible
  link) or several (the two-link flexible chain, one output per input).
* `time_varying_lqr(model, x_d, u_ff, dt, Q, R)`: the finite-horizon discrete Riccati
  recursion along the linearization at `x_d(t)`, the `(n, nu, nx)` gains of
  `TrajectoryTracking`.
* Trajectories: `RestToRest`, `PiecewisePolynomial`, `check_smoothness`.

The controllers that use them are `flexarm.controllers.TrajectoryTracking` (feedforward plus
LQR around `x_d`), `OutputLinearization` (`y'' = v`), `LQI` and `Disturbed`; see
`docs/tip_tracking.md`.
"""

from __future__ import annotations

from .linear import (
    LinearInversion,
    causal_inversion,
    linear_system,
    preview_inversion,
    stable_inversion,
)
from .nonlinear import NonlinearInversion, nonlinear_stable_inversion
from .trajectories import PiecewisePolynomial, RestToRest, check_smoothness
from .tvlqr import time_varying_lqr, zoh

__all__ = [
    "LinearInversion",
    "NonlinearInversion",
    "PiecewisePolynomial",
    "RestToRest",
    "causal_inversion",
    "check_smoothness",
    "linear_system",
    "nonlinear_stable_inversion",
    "preview_inversion",
    "stable_inversion",
    "time_varying_lqr",
    "zoh",
]
