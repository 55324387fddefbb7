"""Time-varying LQR along a trajectory (`flexarm.inversion.time_varying_lqr`, issue 16).

Independent truth: on a linear plant (a rigid link without gravity, whose linearization is
the same at every state) the backward Riccati recursion converges, away from the horizon's
end, to python-control's constant discrete LQR of the zero-order-hold plant (`control.dlqr`,
its own DARE solver), and near it to the continuous LQR as `dt -> 0`; on the nonlinear
flexible link a large fast move is tracked better with the gains along `x_d(t)` than with
the constant gain designed at rest.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from tip_support import LINK

import flexarm as fa
from flexarm import controllers as C
from flexarm import inversion as inv
from flexarm.errors import ParameterError

RIGID = fa.PlanarChain([fa.Link.rigid(2.0, 0.5, joint_inertia=0.05)], gravity=(0.0, 0.0))
Q, R = np.diag([100.0, 1.0]), np.eye(1)


def _ramp(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    t = dt * np.arange(n)
    x_d = np.column_stack([0.5 * t, np.full(n, 0.5)])  # a constant-rate move: u_ff = 0
    return x_d, np.zeros((n, 1))


def test_on_a_linear_plant_it_is_the_constant_lqr_away_from_the_end() -> None:
    dt, n = 1e-3, 3000
    x_d, u_ff = _ramp(n, dt)
    A, B = RIGID.linearization(x_d[0], u_ff[0])
    Ad, Bd = inv.zoh(A, B, dt)
    K_dare, _, _ = control.dlqr(Ad, Bd, Q * dt, R * dt)
    K_ct = fa.lqr(RIGID, x_d[0], Q, R)

    # A zero terminal cost: the gain fades out at the end and is the DARE gain before it.
    K = inv.time_varying_lqr(RIGID, x_d, u_ff, dt, Q, R, Qf=np.zeros((2, 2)))
    assert K.shape == (n, 1, 2)
    # The recursion converges geometrically: 2 s before the end it has converged to 1e-8.
    early = K[: n - 2000]
    assert np.max(np.abs(early - K_dare[None]) / np.abs(K_dare[None])) < 1e-8  # measured 1.9e-9
    assert np.all(np.abs(K[-1]) < 1e-2 * np.abs(K_dare))
    # The discrete gain is the continuous one to O(dt): measured about 1e-3 relative.
    assert np.max(np.abs(K_dare - K_ct) / np.abs(K_ct)) < 1e-2

    # The default terminal cost (the DARE at the last sample) gives the constant gain
    # throughout.
    K_inf = inv.time_varying_lqr(RIGID, x_d, u_ff, dt, Q, R)
    assert np.max(np.abs(K_inf - K_dare[None]) / np.abs(K_dare[None])) < 1e-9


def test_on_the_nonlinear_link_it_tracks_a_large_move_better_than_the_constant_gain() -> None:
    """A swing of the link under gravity from hanging to near the upright (3.0 rad): the
    trajectory `(x_d, u_ff)` is an exact one of the nonlinear model (recorded from a
    high-gain tracking run along the linear stable inverse of a 2.5 rad move), and both
    laws start 0.3 rad off it. The constant gain designed hanging down relies on a gravity
    stiffness that reverses near the top; the gains along `x_d(t)` do not."""
    model = fa.FlexibleLink(**LINK, modes=1, damping_ratio=0.01, gravity=9.81)
    dt = 1e-3
    A, B, Cm = inv.linear_system(model, "tip_angle")
    lin = inv.stable_inversion(A, B, Cm, inv.RestToRest(0.0, 2.5, 1.5, smoothness=3), dt=dt,
                               accuracy=1e-6)  # fmt: skip
    stiff = np.ones(model.nx)
    stiff[0] = 1e4
    K_high = fa.lqr(model, np.zeros(model.nx), np.diag(stiff), np.eye(1))
    record = fa.rollout(model, C.TrajectoryTracking.from_inversion(lin, K_high), lin.x[0],
                        dt=dt, steps=len(lin.t) + 500)  # fmt: skip
    u_ff = record.u[0]
    n = u_ff.shape[0]
    x_d = record.x[0, :n]
    assert record.status[0] == "ok" and 2.9 < x_d[-1, 0] < 3.1

    q = np.diag([10.0, 1.0, 1.0, 1.0])
    K0 = fa.lqr(model, np.zeros(model.nx), q, np.eye(1))
    K_tv = inv.time_varying_lqr(model, x_d, u_ff, dt, q, np.eye(1))
    x0 = x_d[0] + np.array([0.3, 0.0, 0.0, 0.0])

    def hub_error(K) -> tuple[float, float]:
        law = C.TrajectoryTracking(lin.t[0], dt, x_d, u_ff, K)
        res = fa.rollout(model, law, x0, dt=dt, steps=n - 1)
        assert res.status[0] == "ok"
        e = res.x[0, :, 0] - x_d[:, 0]
        return float(np.sqrt(np.mean(e**2))), float(abs(e[-1]))

    (rms_0, end_0), (rms_tv, end_tv) = hub_error(K0), hub_error(K_tv)
    # Measured: hub RMS error 0.190 rad (constant) against 0.104 rad (time-varying); at the
    # end 0.54 rad against 4.4e-4 rad.
    assert rms_tv < 0.7 * rms_0, (rms_tv, rms_0)
    assert end_0 > 0.1 and end_tv < 1e-2, (end_0, end_tv)


def test_bad_input_is_named() -> None:
    x_d, u_ff = _ramp(10, 1e-3)
    with pytest.raises(ParameterError, match=r"x_d has shape \(10, 3\)"):
        inv.time_varying_lqr(RIGID, np.zeros((10, 3)), u_ff, 1e-3)
    with pytest.raises(ParameterError, match=r"dt = -1.0 is invalid"):
        inv.time_varying_lqr(RIGID, x_d, u_ff, -1.0)
    with pytest.raises(ParameterError, match="R must be symmetric positive definite"):
        inv.time_varying_lqr(RIGID, x_d, u_ff, 1e-3, R=np.zeros((1, 1)))
    with pytest.raises(ParameterError, match=r"u_ff has shape"):
        inv.time_varying_lqr(RIGID, x_d, np.zeros((10, 2)), 1e-3)
