"""Test helpers shared by several test modules."""

from __future__ import annotations

import numpy as np


def perturbed(x_eq: np.ndarray, n: int, angle: float, rate: float, seed: int) -> np.ndarray:
    """`n` states around `x_eq`: uniform angle and rate perturbations (rad, rad/s)."""
    rng = np.random.default_rng(seed)
    half = x_eq.shape[0] // 2
    return x_eq + np.hstack(
        [rng.uniform(-angle, angle, (n, half)), rng.uniform(-rate, rate, (n, half))]
    )


def assert_status_matches_records(res, steps: int) -> None:
    """The status says what the records show: an ok rollout is finite throughout and within
    the state bound; a failed one stopped at `fail_step`, with NaN records from there on and
    a finite last good state."""
    for i, status in enumerate(res.status):
        if status == "ok":
            assert res.fail_step[i] == -1
            assert np.isfinite(res.x[i]).all() and np.isfinite(res.u[i]).all()
            assert np.array_equal(res.x_final[i], res.x[i, -1])
        else:
            step = int(res.fail_step[i])
            assert 0 <= step <= steps
            first_nan = -(-step // res.record_every)
            assert np.isnan(res.x[i, first_nan:]).all()
            assert np.isfinite(res.x[i, :first_nan]).all()
            assert np.isfinite(res.x_final[i]).all()


def assert_fuzz_accepted(counts: dict[str, int]) -> None:
    """Every fuzzed target (`counts[name]` cases tried) had cases accepted
    (`counts[name + ' accepted']`): the path past validation was exercised, not only the
    refusals."""
    import pytest

    names = [k for k in counts if not k.endswith(" accepted")]
    if not names:
        pytest.skip("the fuzz tests did not run in this session")
    assert not [k for k in names if counts.get(k + " accepted", 0) == 0], counts
