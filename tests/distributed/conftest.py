"""A real Dask `LocalCluster` of two worker processes, started and stopped here (one per
module), and the command-line helpers of the CLI tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cli"))


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    # No dashboard (it needs bokeh and a port); one thread per worker: two single-threaded
    # workers on the 2-core machine.
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as local:
        yield local


@pytest.fixture(scope="module")
def client(cluster):
    import distributed

    with distributed.Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
        yield c
