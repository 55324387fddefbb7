"""The record cache: freed record arrays' memory serves the next batch, and never its results.

A buffer from the cache holds what its last batch left, so these tests poison the arrays before
freeing them (a value no rollout produces) and compare the next batch bit for bit with one run
on fresh, zeroed memory (the cache emptied first): every record of every rollout must be
written, on every path (the SIMD lanes, the scalar engine, a Python callable in lockstep), with
failures (NaN tails), decimated records and recorded outputs.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import flexarm as fa

POISON = 12345.678  # no state, input or output of these batches


def _address(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def _bits(res: fa.RolloutResult) -> list[np.ndarray]:
    """Every array of a result as raw bits (NaN payloads and signed zeros included)."""
    arrays = [res.x, res.u, res.y, res.x_final]
    return [np.ascontiguousarray(a).view(np.uint64).copy() for a in arrays] + [
        np.asarray(res.status).copy(),
        np.asarray(res.fail_step).copy(),
    ]


def _acrobot_lqr():
    model = fa.Acrobot.seed()
    x_up = np.asarray(model.upright(), dtype=float)
    gain = np.asarray(fa.lqr(model, x_up, Q=np.eye(4), R=np.eye(1)))
    return model, fa.controllers.StateFeedback(gain, x_ref=x_up), x_up, gain


def _batches():
    """(name, zero-argument rollout) pairs, each recording at least 1 MiB of x and u."""
    model, ctrl, x_up, gain = _acrobot_lqr()
    rng = np.random.default_rng(3)
    n = 64
    x0 = x_up + rng.uniform(-0.05, 0.05, (n, 4))
    # Two rollouts start beyond the state bound and fail at once (NaN records).
    x0_failing = x0.copy()
    x0_failing[[5, 40], 2:] = 60.0
    link = fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1, tip_mass=0.1,
        modes=3,
    )  # fmt: skip
    link_x0 = np.zeros((n, link.nx))
    link_x0[:, 0] = rng.uniform(-0.3, 0.3, n)
    hub_pd = fa.controllers.StateFeedback(
        np.r_[2.0, np.zeros(link.nq - 1), 0.5, np.zeros(link.nq - 1)][None, :],
        x_ref=np.r_[0.5, np.zeros(link.nx - 1)],
    )

    def callable_lqr(_t, x):
        return -(x - x_up) @ gain.T

    return [
        ("lanes", lambda: fa.rollout(model, ctrl, x0, dt=0.002, steps=2500)),
        (
            "lanes, failures, outputs",
            lambda: fa.rollout(
                model,
                ctrl,
                x0_failing,
                dt=0.002,
                steps=2500,
                state_bound=50.0,
                outputs=["tip_position", "energy"],
            ),
        ),  # fmt: skip
        (
            "decimated records, steps not a multiple",
            lambda: fa.rollout(model, ctrl, x0, dt=0.002, steps=7001, record_every=3),
        ),
        (
            "scalar engine (rosenbrock), flexible link",
            lambda: fa.rollout(
                link,
                hub_pd,
                link_x0,
                dt=0.002,
                steps=1200,
                integrator="rosenbrock",
                outputs=["tip_position"],
            ),
        ),  # fmt: skip
        (
            "python callable in lockstep",
            lambda: fa.rollout(
                model,
                callable_lqr,
                x0_failing,
                dt=0.002,
                steps=2500,
                state_bound=50.0,
                outputs=["energy"],
            ),
        ),  # fmt: skip
    ]


@pytest.mark.parametrize("name,run", _batches(), ids=[b[0] for b in _batches()])
def test_a_poisoned_cached_buffer_gives_the_fresh_memory_bits(name, run):
    fa.release_record_memory()
    fresh = run()
    reference = _bits(fresh)
    assert fresh.x.nbytes >= 1 << 20, name
    if name.startswith("lanes, failures"):
        assert (fresh.status != "ok").sum() == 2 and np.isnan(fresh.x[5, -1]).all()
    addresses = {_address(fresh.x), _address(fresh.u)}
    for a in (fresh.x, fresh.u, fresh.y):
        a.fill(POISON)
    del fresh, a
    assert fa.record_cache_bytes() > 0

    again = run()
    assert {_address(again.x), _address(again.u)} & addresses, "the cached memory was reused"
    for got, want in zip(_bits(again), reference, strict=True):
        np.testing.assert_array_equal(got, want, err_msg=name)
    assert not (again.x == POISON).any()


def test_a_view_keeps_the_memory_out_of_the_cache_until_it_is_freed():
    model, ctrl, x_up, _ = _acrobot_lqr()
    x0 = np.tile(x_up + 0.01, (64, 1))
    fa.release_record_memory()
    res = fa.rollout(model, ctrl, x0, dt=0.002, steps=2500)
    first_rollout = res.x[0]
    expected = first_rollout.copy()
    u_bytes = res.u.nbytes
    del res
    # Only u went back: x lives on in the view.
    assert fa.record_cache_bytes() == u_bytes
    other = fa.rollout(model, ctrl, x0 + 0.01, dt=0.002, steps=2500)
    np.testing.assert_array_equal(first_rollout, expected)
    assert other.x.base is not None and type(other.x.base).__name__ == "RecordMemory"
    del first_rollout
    assert fa.record_cache_bytes() >= expected.size * 64 * 8
    assert fa.release_record_memory() > 0
    assert fa.record_cache_bytes() == 0


def test_small_records_are_numpys_own():
    model, ctrl, x_up, _ = _acrobot_lqr()
    fa.release_record_memory()
    res = fa.rollout(model, ctrl, x_up, dt=0.002, steps=100)
    assert type(res.x.base).__name__ != "RecordMemory"
    del res
    assert fa.record_cache_bytes() == 0


def test_a_batch_that_fits_only_without_the_cache_frees_it(monkeypatch):
    model, ctrl, x_up, _ = _acrobot_lqr()
    x0 = np.tile(x_up + 0.01, (64, 1))
    fa.release_record_memory()
    fa.rollout(model, ctrl, x0, dt=0.002, steps=2500)  # freed at once: into the cache
    cached = fa.record_cache_bytes()
    assert cached > 0
    needed = 64 * 2501 * (4 + 1) * 8  # x and u
    # Less than the batch needs is free, but with the cache's memory it fits: the batch runs and
    # the cache is emptied for it.
    monkeypatch.setattr(sys.modules["flexarm.rollout"], "available_memory", lambda: needed - 8)
    res = fa.rollout(model, ctrl, x0 + 0.01, dt=0.002, steps=2500)
    assert res.ok.all()
    assert fa.record_cache_bytes() == 0
    # Without the cache's memory it does not fit: refused, naming the sizes.
    del res
    fa.release_record_memory()
    with pytest.raises(MemoryError, match=r"64 rollouts x 2501 records"):
        fa.rollout(model, ctrl, x0, dt=0.002, steps=2500)
