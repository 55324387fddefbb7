"""Batch rollouts: layout, determinism, equivalence of modes, convergence under LQR."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import perturbed

import flexarm as fa


@pytest.fixture(scope="module")
def batch(seed_acrobot, seed_lqr):
    x_up = seed_acrobot.upright()
    x0 = perturbed(x_up, 64, 0.05, 0.1, seed=0)
    ctrl = fa.controllers.StateFeedback(seed_lqr, x_ref=x_up)
    return x0, ctrl


def test_shapes_dtypes_contiguity(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    res = fa.rollout(seed_acrobot, ctrl, x0, dt=0.002, steps=100, record_every=10)
    assert res.t.shape == (11,) and res.x.shape == (64, 11, 4) and res.u.shape == (64, 11, 1)
    assert res.x_final.shape == (64, 4) and res.status.shape == (64,)
    for arr in (res.t, res.x, res.u, res.x_final):
        assert arr.dtype == np.float64 and arr.flags.c_contiguous
    np.testing.assert_array_equal(res.x[:, 0], x0)
    np.testing.assert_array_equal(res.x[:, -1], res.x_final)
    np.testing.assert_allclose(res.t, np.arange(11) * 0.02)
    assert (res.status == "ok").all() and (res.fail_step == -1).all()


def test_single_state_is_a_batch_of_one(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    res = fa.rollout(seed_acrobot, ctrl, x0[0], dt=0.002, steps=50)
    assert res.x.shape == (1, 51, 4)


def test_batch_equals_one_by_one_bit_for_bit(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    whole = fa.rollout(seed_acrobot, ctrl, x0[:16], dt=0.002, steps=300)
    for i in range(16):
        one = fa.rollout(seed_acrobot, ctrl, x0[i], dt=0.002, steps=300)
        np.testing.assert_array_equal(one.x[0], whole.x[i])
        np.testing.assert_array_equal(one.u[0], whole.u[i])


@pytest.mark.parametrize("integrator", ["euler", "semi_implicit_euler", "rk4", "dopri5"])
def test_thread_count_does_not_change_results(seed_acrobot, batch, integrator) -> None:
    x0, ctrl = batch
    kw = dict(dt=0.002, steps=300, integrator=integrator)
    one = fa.rollout(seed_acrobot, ctrl, x0, threads=1, **kw)
    two = fa.rollout(seed_acrobot, ctrl, x0, threads=2, **kw)
    default = fa.rollout(seed_acrobot, ctrl, x0, **kw)
    for other in (two, default):
        assert one.x.tobytes() == other.x.tobytes()
        assert one.u.tobytes() == other.u.tobytes()


def test_lqr_balances_the_seed_acrobot(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    res = fa.rollout(seed_acrobot, ctrl, x0, dt=0.002, steps=2500)
    err = np.linalg.norm(res.x_final - seed_acrobot.upright(), axis=1)
    # Closed-loop poles -2.75 ... -8.0 (LQR, Q = I, R = 1): after 5 s the error has shrunk by
    # about e^(-2.75 * 5) ~ 1e-6 from ~0.1: below 1e-3 with margin.
    assert res.ok.all() and (err < 1e-3).all()


def test_callback_equals_open_loop_bit_for_bit(seed_acrobot) -> None:
    # The lockstep (Python callback) mode and the native mode share one stepper: with the same
    # inputs they give the same bits.
    rng = np.random.default_rng(5)
    n, steps, every = 8, 120, 3
    u = rng.normal(0, 5, (n, steps // every, 1))
    x0 = perturbed(seed_acrobot.hanging(), n, 0.3, 0.3, seed=6)
    calls = []

    def fn(t: float, x: np.ndarray) -> np.ndarray:
        k = int(round(t / (0.005 * every)))
        calls.append(x.shape)
        return u[:, k]

    native = fa.rollout(
        seed_acrobot, fa.controllers.OpenLoop(u), x0, dt=0.005, steps=steps, control_every=every
    )
    lock = fa.rollout(
        seed_acrobot, fa.controllers.Callback(fn), x0, dt=0.005, steps=steps, control_every=every
    )
    assert calls == [(n, 4)] * (steps // every)
    assert native.x.tobytes() == lock.x.tobytes()
    assert native.u.tobytes() == lock.u.tobytes()


def test_zero_order_hold_and_record_stride(seed_acrobot) -> None:
    u = np.arange(10, dtype=float).reshape(10, 1)  # one value per control period
    res = fa.rollout(
        seed_acrobot,
        fa.controllers.OpenLoop(u),
        np.zeros(4),
        dt=0.01,
        steps=40,
        control_every=4,
        record_every=2,
    )
    # Record j at step 2j; the input there is u[(2j) // 4]; the final record holds the last.
    expected = [u[min((2 * j) // 4, 9), 0] for j in range(21)]
    np.testing.assert_array_equal(res.u[0, :, 0], expected)


def test_summary_mode_records_nothing(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    full = fa.rollout(seed_acrobot, ctrl, x0, dt=0.002, steps=200)
    summary = fa.rollout(seed_acrobot, ctrl, x0, dt=0.002, steps=200, record_every=0)
    assert summary.x.shape == (64, 0, 4) and summary.t.shape == (0,)
    np.testing.assert_array_equal(summary.x_final, full.x_final)


def test_per_rollout_models(seed_acrobot, seed_lqr) -> None:
    masses = [4.0, 8.0, 12.0]
    models = [seed_acrobot.replace(m2=m) for m in masses]
    x0 = np.tile(seed_acrobot.hanging() + [0.3, 0, 0, 0], (3, 1))
    res = fa.rollout(models, fa.controllers.ZeroInput(), x0, dt=0.002, steps=200)
    for i, m in enumerate(models):
        one = fa.rollout(m, fa.controllers.ZeroInput(), x0[i], dt=0.002, steps=200)
        np.testing.assert_array_equal(one.x[0], res.x[i])
    assert not np.array_equal(res.x[0], res.x[2])


def test_passive_energy_is_conserved_in_a_batch(seed_acrobot) -> None:
    x0 = perturbed(seed_acrobot.hanging(), 8, 1.5, 1.0, seed=7)
    res = fa.rollout(seed_acrobot, fa.controllers.ZeroInput(), x0, dt=1e-3, steps=10_000)
    for i in range(8):
        e0 = sum(seed_acrobot.energy(x0[i]))
        e1 = sum(seed_acrobot.energy(res.x_final[i]))
        # RK4 at dt = 1e-3 over 10 s (issue target 1e-6 relative to the energy scale, 160 J).
        assert abs(e1 - e0) / 160.0 < 1e-6


def test_divergence_is_flagged_per_rollout(seed_acrobot) -> None:
    # Every 10th rollout gets a huge torque and crosses the state bound; the rest are untouched.
    n = 50
    u = np.zeros((n, 100, 1))
    u[::10] = 1e9
    x0 = np.zeros((n, 4))
    res = fa.rollout(
        seed_acrobot, fa.controllers.OpenLoop(u), x0, dt=0.01, steps=100, state_bound=1e3
    )
    bad = np.zeros(n, bool)
    bad[::10] = True
    assert (res.status[bad] == "diverged").all() and res.ok[~bad].all()
    assert (res.fail_step[bad] >= 1).all()
    k = res.fail_step[0]
    assert np.isnan(res.x[0, k:]).all() and np.isfinite(res.x[0, :k]).all()
    np.testing.assert_array_equal(res.x[~bad], 0.0)


def test_progress_is_reported(seed_acrobot, batch) -> None:
    x0, ctrl = batch
    seen = []
    fa.rollout(
        seed_acrobot, ctrl, x0, dt=0.002, steps=100, progress=lambda d, t: seen.append((d, t))
    )
    assert seen and seen[-1] == (64, 64)


def test_first_rollout_gives_chunks_the_one_batch_results() -> None:
    """A batch run in chunks with `first_rollout` (as `map_rollouts` and the command line's
    chunks do) equals the one batch bit for bit, also where the controller depends on the
    rollout index: a seeded noise stream per rollout and a population's members. Without the
    offset the second chunk would replay the first chunk's noise and members."""
    acro = fa.Acrobot.seed()
    top = acro.upright()
    k = fa.lqr(acro, top)
    x0 = top + np.random.default_rng(4).normal(0.0, 0.02, (10, 4))
    members = [
        fa.controllers.StateFeedback(k * gain, x_ref=top, wrap_angles=True) for gain in (1.0, 1.3)
    ]
    law = fa.controllers.Disturbed(
        fa.controllers.Population(members, rollouts_per_member=5),
        [fa.controllers.Noise(std=0.3, bandwidth=50.0), fa.controllers.Noise(
            std=0.01, bandwidth=100.0, index=1, channel="measurement")],
        seed=11,
    )  # fmt: skip
    kwargs = dict(dt=0.005, steps=200)
    whole = fa.rollout(acro, law, x0, **kwargs)
    parts = [fa.rollout(acro, law, x0[lo:hi], first_rollout=lo, study_rollouts=10, **kwargs)
             for lo, hi in ((0, 3), (3, 7), (7, 10))]  # fmt: skip
    for name in ("x", "u", "x_final"):
        assert np.array_equal(
            np.concatenate([getattr(p, name) for p in parts]), getattr(whole, name)
        ), name
    # The index matters: rows 3..7 as rollouts 0..3 see other noise and other members.
    replayed = fa.rollout(acro, law, x0[3:7], study_rollouts=10, **kwargs)
    assert not np.array_equal(replayed.u, whole.u[3:7])
    with pytest.raises(ValueError, match=r"first_rollout = -1"):
        fa.rollout(acro, law, x0[:2], first_rollout=-1, study_rollouts=10, **kwargs)
    with pytest.raises(
        ValueError, match=r"study_rollouts = 10 is invalid.*first_rollout \+ N = 11"
    ):
        fa.rollout(acro, law, x0[:3], first_rollout=8, study_rollouts=10, **kwargs)
    with pytest.raises(ValueError, match=r"first_rollout = 3 is invalid.*study_rollouts"):
        fa.rollout(acro, law, x0[:3], first_rollout=3, **kwargs)
    # The population is still checked against the study's size.
    with pytest.raises(ValueError, match=r"N = 12 is invalid: expected 10 rollouts"):
        fa.rollout(acro, law, x0[:3], first_rollout=0, study_rollouts=12, **kwargs)
