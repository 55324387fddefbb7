"""`metrics.tip_vibration` and `metrics.peak_torque` over the whole batch at once against the
one-rollout-at-a-time forms they replaced, bit for bit: numpy reduces each rollout's window in
the same order either way (the mean over time summed record after record, the mean of the
squared distances along a contiguous row summed pairwise); a maximum is exact in any order."""

import numpy as np
import pytest

from flexarm.cli import metrics


def one_at_a_time(tip: np.ndarray, window: float) -> np.ndarray:
    """The loop `tip_vibration` was: rollout by rollout, NaN where the window is not finite."""
    n, n_t, _ = tip.shape
    start = int(np.floor((1.0 - window) * (n_t - 1)))
    out = np.full(n, np.nan)
    for i in range(n):
        p = np.ascontiguousarray(tip[i, start:])
        if not np.isfinite(p).all():
            continue
        out[i] = np.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean())
    return out


@pytest.mark.parametrize("n_t", [1, 2, 9, 301, 1501])
@pytest.mark.parametrize("window", [0.0, 0.25, 1.0])
def test_tip_vibration_equals_the_per_rollout_loop_bit_for_bit(n_t, window):
    rng = np.random.default_rng(n_t)
    n = 37
    # Offsets far from zero, amplitudes over decades: rounding differs if the order does.
    tip = rng.normal(size=(n, 1, 2)) * 3 + rng.normal(size=(n, n_t, 2)) * np.logspace(
        -9, 0, n
    ).reshape(n, 1, 1)
    tip[3, -1, 0] = np.nan
    tip[5, 0, 1] = np.inf
    tip[7, -1, 1] = -np.inf
    got = metrics.tip_vibration(tip, window)
    want = one_at_a_time(tip, window)
    assert got.shape == (n,)
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
    assert np.isnan(got[3]) and np.isnan(got[7])


def test_tip_vibration_of_a_strided_view_equals_the_loop():
    rng = np.random.default_rng(5)
    y = rng.normal(size=(11, 400, 5))
    tip = y[:, :, 1:3]  # the tip columns of a recorded output array: not contiguous
    got = metrics.tip_vibration(tip, 0.3)
    want = one_at_a_time(tip, 0.3)
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))


def test_peak_torque_equals_nanmax_row_by_row_bit_for_bit():
    rng = np.random.default_rng(11)
    u = rng.normal(size=(9, 50, 2)) * 3.0
    u[1, 20:] = np.nan  # a failed rollout: NaN records from its failure on
    u[2] = np.nan  # failed at the start
    u[3, :, 0] = -0.0
    u[3, :, 1] = 0.0
    u[4, 7, 1] = -np.inf
    u[5, 0, 0] = np.nan  # a lone NaN among finite records
    got = metrics.peak_torque(u)
    want = np.full(9, np.nan)
    for i in range(9):
        row = np.abs(u[i]).ravel()
        if not np.isnan(row).all():
            want[i] = np.nanmax(row)
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
    assert np.isnan(got[2]) and got[4] == np.inf
    assert np.isnan(metrics.peak_torque(np.zeros((3, 0, 1)))).all()


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("n_t", [9, 202, 601])
def test_tip_vibration_of_one_or_two_rollouts_equals_the_loop(n, n_t):
    # A CLI run records one rollout: numpy drops a length-1 axis, so a mean over time that
    # leaves the summation order to numpy would become a pairwise sum there.
    rng = np.random.default_rng(n_t + n)
    tip = 0.7 + rng.normal(size=(n, n_t, 2)) * 1e-4
    recorded = tip.copy()
    for window in (0.3, 0.3334, 1.0):
        got = metrics.tip_vibration(tip, window)
        want = one_at_a_time(tip, window)
        np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
    np.testing.assert_array_equal(tip, recorded)  # the records are read, never overwritten
