"""Recoverable `Switching` (issue 12): the balance law hands back to the swing-up when the
state leaves a larger region, and `Switching` runs a Python `Callback` leg too."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa

C = fa.controllers
TOP = np.array([np.pi, 0.0, 0.0, 0.0])

# The reproducer on Drake's plant: caught at the edge of the region, the saturated LQR
# loses the arm and, latched, spins for ever.
X_LOST = [0.04970058642938968, 0.03184390092585135, 0.03348919449214621, -0.03175183274973037]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _balanced(res: fa.RolloutResult) -> np.ndarray:
    """Within 0.05 rad and 0.1 rad/s of the upright over the whole last second."""
    last = res.x[:, -11:, :]
    return (
        (np.abs(_wrap(last[..., 0] - np.pi)) < 0.05)
        & (np.abs(_wrap(last[..., 1])) < 0.05)
        & (np.abs(last[..., 2]) < 0.1)
        & (np.abs(last[..., 3]) < 0.1)
    ).all(axis=1) & (res.status == "ok")


def test_reproducer_latched_spins_recoverable_balances() -> None:
    drake = fa.Acrobot.spong1995(b1=0.1, b2=0.1, gravity=(0, -9.81))
    latched = C.swing_up_and_balance(drake, leave_level=None)
    res = fa.rollout(drake, latched, X_LOST, dt=0.002, steps=10_000, record_every=50)
    assert not _balanced(res)[0]
    assert abs(res.x[0, -1, 1]) > 100.0  # the elbow has turned many times
    recoverable = C.swing_up_and_balance(drake)
    res = fa.rollout(drake, recoverable, X_LOST, dt=0.002, steps=10_000, record_every=50)
    assert _balanced(res)[0]
    assert np.nanmax(np.abs(res.u)) <= 20.0


def test_leave_region_hands_back_and_hysteresis_holds() -> None:
    """The switching logic along a sequence of states, on a region in theta1 only: entry
    within 0.1 rad of the upright, leave beyond 0.3 rad. Recoverable: second between the two
    boundaries, first again beyond 0.3 rad until the state re-enters within 0.1 rad. Latched:
    second from the first entry on."""
    from flexarm.controllers.combinators import _PythonSwitching

    acro = fa.Acrobot.spong1995()
    enter = C.ball(TOP, [0.1, np.inf, np.inf, np.inf]).build(acro)
    leave = C.ball(TOP, [0.3, np.inf, np.inf, np.inf]).build(acro)
    one = lambda t, x: np.full((len(x), 1), 1.0)  # noqa: E731
    two = lambda t, x: np.full((len(x), 1), 2.0)  # noqa: E731
    xs = np.array([TOP + [d, 0, 0, 0] for d in (0.5, 0.05, 0.2, 0.4, 0.2, 0.05)])
    for region, expected in ((leave, [1, 2, 2, 1, 1, 2]), (None, [1, 2, 2, 2, 2, 2])):
        law = _PythonSwitching(one, two, enter, region)
        got = [law(0.0, x[None, :])[0, 0] for x in xs]
        assert got == expected
    # The native instance follows the same sequence (its rollout, one state per step, is
    # checked against this logic in the next test); a fresh instance knows only the entry.
    first = C.Callback(one)
    native = C.Switching(C.ZeroInput(), C.StateFeedback(np.zeros((1, 4))), C.ball(TOP, 0.1))
    assert native.build(acro).control(0.0, TOP).shape == (1,)
    assert isinstance(C.Switching(first, C.ZeroInput(), C.ball(TOP, 0.1)).build(acro),
                      _PythonSwitching)  # fmt: skip


def test_switching_with_a_callback_leg_matches_the_native_switch() -> None:
    """The swing-up as a Python Callback (calling the native law statelessly) inside a
    recoverable Switching gives the native rollout to rounding: same switches, same torques."""
    drake = fa.Acrobot.drake()
    native = C.swing_up_and_balance(drake)
    swing = native.first.build(drake)
    py_leg = C.Callback(lambda t, x: swing.control(t, x))
    mixed = C.Switching(py_leg, native.second, native.condition, native.leave)
    x0 = np.random.default_rng(7).uniform(-0.05, 0.05, (4, 4))
    x0[0] = X_LOST
    a = fa.rollout(drake, native, x0, dt=0.002, steps=4000, record_every=20)
    b = fa.rollout(drake, mixed, x0, dt=0.002, steps=4000, record_every=20)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)


@pytest.mark.parametrize("preset", ["drake", "spong1995"])
def test_recoverable_swing_up_balances_drake_1024(preset: str) -> None:
    """1024 starts within +-0.05 rad and +-0.05 rad/s of hanging at rest, RK4 at 2 ms for
    20 s, `swing_up_and_balance` with its defaults (recoverable, catch at 600, leave at 2000).
    Measured 1021 / 1024 on Drake's plant (99.7 %; 1015 with the former catch level 1000,
    1008 latched) and 1024 / 1024 on Spong's; the issue's target, required here: >= 99.5 %
    (1019)."""
    arm = getattr(fa.Acrobot, preset)()
    ctrl = C.swing_up_and_balance(arm)
    x0 = np.random.default_rng(1995).uniform(-0.05, 0.05, (1024, 4))
    res = fa.rollout(arm, ctrl, x0, dt=0.002, steps=10_000, record_every=50)
    ok = _balanced(res)
    print(f"{preset}: {ok.sum()} / 1024 balanced")
    assert ok.mean() >= 0.995
    assert ok.sum() > 1008


def test_dm_control_gains_balance_dm_control_1024() -> None:
    """dm_control's acrobot (gear 2, b = 0.05) with its documented swing-up keywords
    (`DM_CONTROL_GAINS`) on the same 1024 starts as above, RK4 at 2 ms for 20 s. Measured 1019
    / 1024 (99.5 %, the issue's target, required here) and 1021 / 1024 on an independent set
    (seed 7); the defaults balance none."""
    from flexarm.controllers.swing_up import DM_CONTROL_GAINS

    arm = fa.Acrobot.dm_control()
    ctrl = C.swing_up_and_balance(arm, **DM_CONTROL_GAINS)
    x0 = np.random.default_rng(1995).uniform(-0.05, 0.05, (1024, 4))
    res = fa.rollout(arm, ctrl, x0, dt=0.002, steps=10_000, record_every=50)
    ok = _balanced(res)
    print(f"dm_control: {ok.sum()} / 1024 balanced")
    assert ok.mean() >= 0.995
    assert np.nanmax(np.abs(res.u)) <= 20.0
    assert not _balanced(fa.rollout(arm, C.swing_up_and_balance(arm), x0[:8], dt=0.002,
                                    steps=10_000, record_every=50)).any()  # fmt: skip
