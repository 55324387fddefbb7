"""Integral action and disturbances (issue 16): LQI against a constant hub torque, the plain
LQR offset predicted by the linear model's DC gain, and the disturbance combinator."""

from __future__ import annotations

import numpy as np
import pytest
from tip_support import link

import flexarm as fa
from flexarm import controllers as C

STEP = 0.2  # N m, from t = 0.2 s


def _setup():
    model = link(2, 0.05)
    A, B = (np.asarray(m) for m in model.linearization(np.zeros(model.nx), np.zeros(1)))
    Cy = np.asarray(model.output_jacobian(np.zeros(model.nx), "tip_angle"))
    q = np.ones(model.nx)
    q[0] = 100.0
    return model, A, B, Cy, q


def test_lqi_rejects_a_constant_torque_and_lqr_settles_at_the_dc_gain() -> None:
    model, A, B, Cy, q = _setup()
    x0 = np.zeros(model.nx)
    d = [C.Step(0.2, STEP)]
    lqi = C.LQI.design(model, Cy, [0.0], Q=q, Qi=[1e3])
    lqr = C.StateFeedback(fa.lqr(model, x0, np.diag(q), np.eye(1)))
    res = fa.rollout(model, C.Disturbed(lqi, d), x0, dt=1e-3,
                     steps=12000, outputs=["tip_angle"], record_every=100)  # fmt: skip
    plain = fa.rollout(model, C.Disturbed(lqr, d), x0, dt=1e-3, steps=12000,
                       outputs=["tip_angle"], record_every=100)  # fmt: skip
    # Without integral action: x_ss = -(A - B K)^-1 B d, e_ss = C x_ss (the DC gain).
    K = lqr.K
    predicted = float((Cy @ -np.linalg.solve(A - B @ K, B[:, 0] * STEP))[0])
    e_plain = plain.y[0, -1, 0]
    # Closed-loop poles are all faster than 0.5 /s here: after 12 s the transient is below
    # 1e-9 of the offset; RK4 at 1 ms leaves the equilibrium exact.
    assert e_plain == pytest.approx(predicted, rel=1e-6), (e_plain, predicted)
    # With it: the tip error goes below 1e-6 of the offset the step causes.
    e_lqi = res.y[0, -1, 0]
    assert abs(e_lqi) < 1e-6 * abs(predicted), (e_lqi, predicted)
    assert res.status[0] == plain.status[0] == "ok"


def test_anti_windup_limits_the_overshoot_under_saturation() -> None:
    model, A, B, Cy, q = _setup()
    x0 = np.zeros(model.nx)
    # A set point the saturated input reaches slowly: the integrator winds up without
    # anti-windup and overshoots.
    kw = dict(Q=q, Qi=[1e3], u_max=0.3)
    outs = {}
    for mode in ("clamp", "none"):
        law = C.LQI.design(model, Cy, [0.5], anti_windup=mode, **kw)
        r = fa.rollout(model, law, x0, dt=1e-3, steps=8000, outputs=["tip_angle"])
        outs[mode] = r.y[0, :, 0]
    over_clamp = np.max(outs["clamp"]) - 0.5
    over_none = np.max(outs["none"]) - 0.5
    assert over_none > 2 * max(over_clamp, 1e-3), (over_clamp, over_none)
    assert abs(outs["clamp"][-1] - 0.5) < 1e-3


def test_noise_is_seeded_per_rollout_and_thread_independent() -> None:
    model = link(2, 0.05)
    x0 = np.zeros((3, model.nx))
    law = C.Disturbed(C.ZeroInput(), [C.Noise(0.1, 50.0), C.Pulse(0.01, 0.005, 1.0)], seed=7)
    a = fa.rollout(model, law, x0, dt=1e-3, steps=400, threads=1)
    b = fa.rollout(model, law, x0, dt=1e-3, steps=400, threads=2)
    np.testing.assert_array_equal(a.u, b.u)
    u = a.u[:, :-1, 0]
    assert not np.allclose(u[0], u[1])  # each rollout its own realization
    pulse = (a.t[:-1] >= 0.01) & (a.t[:-1] < 0.015)
    noise = u[:, ~pulse]
    # Stationary std 0.1 (band-limited, 50 rad/s: correlation time 20 ms, ~20 independent
    # samples per rollout over 0.4 s: 15 % scatter of the estimate).
    assert np.std(noise) == pytest.approx(0.1, rel=0.35)
    # Lag-1 correlation exp(-50 * 1 ms) = 0.951.
    r1 = np.mean([np.corrcoef(n[:-1], n[1:])[0, 1] for n in noise])
    assert r1 == pytest.approx(np.exp(-0.05), abs=0.03)
    c = fa.rollout(model, C.Disturbed(C.ZeroInput(), [C.Noise(0.1, 50.0)], seed=8), x0,
                   dt=1e-3, steps=400)  # fmt: skip
    assert not np.allclose(c.u[0], a.u[0])


def test_measurement_disturbance_moves_the_regulated_point() -> None:
    # A constant offset on the measured hub angle: LQR regulates the measured angle, so the
    # true hub settles at -offset.
    model = link(2, 0.05)
    x0 = np.zeros(model.nx)
    lqr = C.StateFeedback(fa.lqr(model, x0, np.diag([100.0, 1, 1, 1, 1, 1]), np.eye(1)))
    law = C.Disturbed(lqr, [C.Step(0.0, 0.01, index=0, channel="measurement")])
    res = fa.rollout(model, law, x0, dt=1e-3, steps=10000, record_every=100)
    assert res.x[0, -1, 0] == pytest.approx(-0.01, rel=1e-6)


def test_bad_disturbances_name_the_field() -> None:
    model = link(2)
    with pytest.raises(ValueError, match=r"disturbance 0 index = 3 is invalid"):
        fa.rollout(model, C.Disturbed(C.ZeroInput(), [C.Step(0.0, 1.0, index=3)]),
                   np.zeros(model.nx), dt=1e-3, steps=2)  # fmt: skip
    with pytest.raises(ValueError, match=r"channel = 'output' is invalid"):
        C.Step(0.0, 1.0, channel="output").row()
    with pytest.raises(ValueError, match=r"disturbance 0 bandwidth = 0 is invalid"):
        fa.rollout(model, C.Disturbed(C.ZeroInput(), [C.Noise(0.1, 0.0)]),
                   np.zeros(model.nx), dt=1e-3, steps=2)  # fmt: skip
