"""A real Dask `LocalCluster` of two worker processes, started and stopped here (one per
module that uses it)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    # Diagnostics on a free port (8787 may be taken); one thread per worker: two single-threaded
    # workers on the 2-core machine.
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as local:
        yield local


@pytest.fixture(scope="module")
def client(cluster):
    import distributed

    with distributed.Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
        yield c
