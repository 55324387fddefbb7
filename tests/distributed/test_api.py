"""`flexarm.distributed.map_rollouts` on a real two-process LocalCluster equals `fa.rollout`
bit for bit, and `import flexarm` leaves Dask alone."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import flexarm as fa

pytest.importorskip("distributed")

from flexarm import distributed as fd  # noqa: E402


def test_map_rollouts_equals_local_rollout_bit_for_bit(client):
    """A Monte Carlo batch (one model per rollout, 11 rollouts in chunks of 3, so the last chunk
    is short) with recorded outputs: every array equals the one-process run's."""
    acro = fa.Acrobot.seed()
    up = acro.upright()
    ctrl = fa.controllers.StateFeedback(fa.lqr(acro, up), x_ref=up, u_max=30.0)
    rng = np.random.default_rng(7)
    models = [acro.replace(m2=float(m)) for m in rng.uniform(7.0, 9.0, 11)]
    x0 = up + rng.uniform(-1, 1, (11, 4)) * [0.1, 0.1, 0.2, 0.2]
    kw = {"dt": 0.002, "steps": 400, "record_every": 10, "outputs": ["tip_position", "energy"]}
    seen = []
    dask = fd.map_rollouts(client, models, ctrl, x0, chunk=3,
                           progress=lambda d, n: seen.append((d, n)), **kw)  # fmt: skip
    local = fa.rollout(models, ctrl, x0, **kw)
    for name in ("t", "x", "u", "x_final", "fail_step", "y"):
        assert getattr(dask, name).tobytes() == getattr(local, name).tobytes(), name
    assert list(dask.status) == list(local.status) and dask.output_names == local.output_names
    # Progress counts finished rollouts over the cluster, chunk by chunk, to the total.
    assert sorted(d for d, _ in seen) == [d for d, _ in seen] and seen[-1] == (11, 11)
    assert len(seen) == 4

    one = fd.map_rollouts(client, acro, ctrl, x0, chunk=5, **kw)  # one model shared
    ref = fa.rollout(acro, ctrl, x0, **kw)
    assert one.x.tobytes() == ref.x.tobytes() and one.u.tobytes() == ref.u.tobytes()


def test_rollout_with_a_client_dispatches_to_dask_bit_for_bit(client):
    """`fa.rollout(..., client=)` runs on the cluster (chunks of 4 over 9 rollouts, the last
    short) and equals the local call; progress callbacks count rollouts to the total."""
    link = fa.FlexibleLink.classic(modes=2)
    ctrl = fa.controllers.JointPD(fa.references.setpoint([0.4]), kp=20.0, kd=2.0)
    x0 = np.zeros((9, link.nx))
    x0[:, 0] = np.linspace(-0.2, 0.2, 9)
    kw = {"dt": 1e-3, "steps": 300, "record_every": 5, "outputs": ["tip_angle"]}
    seen = []
    dask = fa.rollout(link, ctrl, x0, client=client, chunk=4,
                      progress=lambda d, n: seen.append((d, n)), **kw)  # fmt: skip
    local = fa.rollout(link, ctrl, x0, **kw)
    for name in ("t", "x", "u", "x_final", "fail_step", "y"):
        assert getattr(dask, name).tobytes() == getattr(local, name).tobytes(), name
    assert list(dask.status) == list(local.status)
    assert len(seen) == 3 and seen[-1] == (9, 9)


def test_chunks_keep_their_rollout_indices_on_dask(client):
    """A controller that depends on the rollout index (seeded noise per rollout, a population
    of two gains over 5 rollouts each) gives on the cluster, in chunks of 3, the one-process
    batch bit for bit: each chunk runs its rows as the study's rollouts `lo ..`."""
    acro = fa.Acrobot.seed()
    up = acro.upright()
    k = fa.lqr(acro, up)
    members = [fa.controllers.StateFeedback(k * g, x_ref=up, wrap_angles=True) for g in (1, 1.3)]
    law = fa.controllers.Disturbed(
        fa.controllers.Population(members, rollouts_per_member=5),
        [fa.controllers.Noise(std=0.3, bandwidth=50.0)],
        seed=5,
    )
    x0 = up + np.random.default_rng(2).normal(0.0, 0.02, (10, 4))
    kw = {"dt": 0.005, "steps": 200}
    dask = fa.rollout(acro, law, x0, client=client, chunk=3, **kw)
    local = fa.rollout(acro, law, x0, **kw)
    assert dask.x.tobytes() == local.x.tobytes() and dask.u.tobytes() == local.u.tobytes()


def test_a_failing_chunk_raises_its_error_here(client):
    acro = fa.Acrobot.seed()
    with pytest.raises(ValueError, match="dt"):
        fd.map_rollouts(client, acro, fa.controllers.ZeroInput(), np.zeros((4, 4)), chunk=2,
                        retries=0, dt=-1.0, steps=10)  # fmt: skip


def test_import_flexarm_does_not_import_dask():
    code = (
        "import sys, flexarm, flexarm.cli.rollout, flexarm.cli.execution\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\n"
        "assert not bad, bad\n"
        "flexarm.distributed\n"
        "assert 'distributed' not in sys.modules\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
