"""The tip-tracking comparison of `docs/tip_tracking.md`: one rest-to-rest tip move of a
flexible link under four controllers, all with the same torque limit and time axis.

A failed rollout (the causal inverse) has `rms = inf`.

(a) rigid computed torque on the hub (the seed's law, `delta = 0`), (b) output redefinition
(input-output linearization of `point(alpha)`, `alpha` below critical), (c) causal exact
inversion of the tip (input-output linearization of `tip_angle`: the zero dynamics diverge),
(d) stable inversion plus LQR around `x_d(t)` (`TrajectoryTracking`). The rollout's time 0 is
`-t_pre` of the trajectory, so the stable inverse can pre-actuate; the causal laws follow the
same trajectory, shifted to the same axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import controllers as C
from .. import references
from ..linear import lqr
from ..rollout import rollout
from .linear import LinearInversion, linear_system, stable_inversion
from .trajectories import RestToRest

__all__ = ["TipTrackingRun", "compare_tip_tracking"]


@dataclass
class TipTrackingRun:
    """One controller's rollout: `t` `(T,)` trajectory time (s), `tip` and `tip_desired`
    `(T,)` (rad), `u` `(T,)` hub torque (N m), `deflection` `(T,)` the largest modal
    coordinate (m), `status` (the rollout's), `rms` the tip RMS error over the finite records
    (rad)."""

    name: str
    t: np.ndarray
    tip: np.ndarray
    tip_desired: np.ndarray
    u: np.ndarray
    deflection: np.ndarray
    status: str
    rms: float


def compare_tip_tracking(
    model,
    move: RestToRest,
    *,
    u_max: float,
    alpha: float = 0.7,
    dt: float = 1e-3,
    accuracy: float = 1e-6,
    settle: float = 0.5,
    bandwidth: float = 20.0,
    which: tuple[str, ...] = ("rigid", "redefined", "causal", "stable"),
) -> tuple[dict[str, TipTrackingRun], LinearInversion]:
    """Runs the four laws on `model` (at rest at `x = 0`) for the tip move `move`
    (`smoothness=2`, a quintic that native references share) with the torque limit `u_max`
    (N m); outer-loop natural frequency `bandwidth` (rad/s) for the causal laws. Returns the
    runs by name and the stable inverse."""
    A, B, Cm = linear_system(model, "tip_angle")
    inv = stable_inversion(A, B, Cm, move, dt=dt, accuracy=accuracy)
    t_pre = inv.t_pre
    steps = int(round((inv.t[-1] - inv.t[0] + settle) / dt))
    shifted = references.quintic([move.y0], [move.y1], move.duration, t0=move.t0 + t_pre)
    x0 = np.zeros(model.nx)
    laws = {}
    if "rigid" in which:
        laws["rigid"] = C.ComputedTorque.from_natural_frequency(model, shifted, bandwidth, 1.0)
    if "redefined" in which:
        laws["redefined"] = C.OutputLinearization.from_natural_frequency(
            f"point:{alpha!r}", shifted, bandwidth, 1.0
        )
    if "causal" in which:
        laws["causal"] = C.OutputLinearization.from_natural_frequency(
            "tip_angle", shifted, bandwidth, 1.0
        )
    if "stable" in which:
        q = np.ones(model.nx)
        q[0] = 1e4  # hub angle; the modes and rates at unit weight
        K = lqr(model, x0, np.diag(q), np.eye(1))
        laws["stable"] = C.TrajectoryTracking.from_inversion(inv, K)
    runs = {}
    for name, law in laws.items():
        res = rollout(model, C.Saturated(law, u_max), x0, dt=dt, steps=steps,
                      outputs=["tip_angle"], state_bound=1e3)  # fmt: skip
        t = res.t + inv.t[0]
        tip = res.y[0, :, 0]
        want = move(t)
        ok = np.isfinite(tip)
        err = tip[ok] - want[ok]
        runs[name] = TipTrackingRun(
            name=name, t=t, tip=tip, tip_desired=want, u=res.u[0, :, 0],
            deflection=np.max(np.abs(res.x[0, :, 1 : model.nq]), axis=1),
            status=str(res.status[0]),
            rms=float(np.sqrt(np.mean(err**2))) if res.status[0] == "ok" else np.inf,
        )  # fmt: skip
    return runs, inv
