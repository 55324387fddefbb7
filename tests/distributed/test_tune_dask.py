"""`flexarm.tune` and `flexarm bench run` on a real two-process Dask LocalCluster (issue 17):
the same tuned parameters and metrics as the local run, bit for bit (on a task with seeded
sensor noise, so the parts' rollout offsets are checked too); a checkpoint resumes on the
cluster; a worker killed mid-run is replaced and the run completes equal; an unreachable
scheduler fails fast; importing the tuning and benchmark modules leaves Dask alone."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from flexarm import bench
from flexarm.bench.task import Task
from flexarm.cli import main
from flexarm.tune import tune

pytest.importorskip("distributed")
pytest.importorskip("cma")


def small_task(**changes) -> Task:
    """Version 2 of the flexible rest-to-rest task (noise, quantization, delay), small."""
    return bench.task("flexible_rest_to_rest@v2").replace(
        **{"n_train": 3, "n_eval": 4, "steps": 300, **changes}
    )


def assert_same_tuning(a, b) -> None:
    for name in ("best", "candidates", "costs", "history"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert (a.best_cost, a.n_rollouts, a.generations) == (b.best_cost, b.n_rollouts, b.generations)


@pytest.mark.parametrize("method", ["cma", "de"])
def test_tuning_on_the_cluster_equals_the_local_run_bit_for_bit(client, method) -> None:
    task = small_task()
    fam = bench.family(task, "pd")
    kw = {"method": method, "seed": 3, "population": 7 if method == "de" else 5,
          "progress": False, "threads": 1}  # fmt: skip
    local = tune(fam, task, 3 * kw["population"] * task.n_train, **kw)
    # Parts of 2 members: 5 or 7 candidates never split evenly, so parts start at odd members.
    dask = tune(fam, task, 3 * kw["population"] * task.n_train, client=client, chunk=2, **kw)
    assert_same_tuning(local, dask)
    default = tune(fam, task, 3 * kw["population"] * task.n_train, client=client, **kw)
    assert_same_tuning(local, default)


def test_a_checkpoint_resumes_on_the_cluster_to_the_local_result(client, tmp_path) -> None:
    task = small_task()
    fam = bench.family(task, "pd")
    kw = {"method": "cma", "seed": 1, "population": 4, "progress": False}
    full = tune(fam, task, 4 * 4 * task.n_train, **kw)
    path = tmp_path / "run.npz"
    tune(fam, task, 4 * 4 * task.n_train, checkpoint=path, **kw)
    with np.load(path) as data:  # keep the first generation, as if stopped there
        kept = {k: data[k] for k in ("header", "p0", "c0")}
    np.savez(path, n=np.array(1), **kept)
    resumed = tune(fam, task, 4 * 4 * task.n_train, checkpoint=path, client=client, chunk=3,
                   **kw)  # fmt: skip
    assert_same_tuning(full, resumed)


def read_outputs(folder) -> tuple[dict, dict]:
    table = pq.read_table(folder / "rollouts.parquet").to_pydict()
    return table, json.loads((folder / "tuning.json").read_text())


def test_bench_run_quick_on_the_cluster_writes_the_local_files(cluster, tmp_path) -> None:
    common = ["bench", "run", "flexible_rest_to_rest@v2", "--controllers", "pd,fuzzy",
              "--quick", "--no-plot", "--quiet", "--threads", "1"]  # fmt: skip
    assert main([*common, "-o", str(tmp_path / "local")]) == 0
    address = cluster.scheduler_address
    assert (
        main([*common, "-o", str(tmp_path / "dask"), "--scheduler", address, "--chunk", "3"]) == 0
    )
    local, dask = read_outputs(tmp_path / "local"), read_outputs(tmp_path / "dask")
    assert local[1] == dask[1]  # tuned parameters, training costs, histories
    assert local[0].keys() == dask[0].keys()
    for name, column in local[0].items():
        other = dask[0][name]
        if isinstance(column[0], float):  # NaN (never settled) equals NaN here
            assert np.array(column).tobytes() == np.array(other).tobytes(), name
        else:
            assert column == other, name
    assert set(local[0]["task_version"]) == {2}


def test_a_killed_worker_is_replaced_and_the_tuning_completes_equal(cluster, client) -> None:
    task = small_task(steps=1500, n_train=8)
    fam = bench.family(task, "pd")
    kw = {"method": "cma", "seed": 5, "population": 8, "progress": False, "threads": 1}
    budget = 4 * 8 * task.n_train
    local = tune(fam, task, budget, **kw)
    pids = client.run(os.getpid)
    out: dict = {}

    def run() -> None:
        try:
            out["result"] = tune(fam, task, budget, client=client, chunk=1, **kw)
        except BaseException as exc:  # pragma: no cover - reported below
            out["error"] = exc

    worker = threading.Thread(target=run)
    worker.start()
    # SIGKILL a worker process as soon as it runs a part: the part is lost with it and the
    # scheduler runs it again (on the other worker, or on the replacement the nanny starts).
    deadline = time.monotonic() + 120
    busy: list[str] = []
    while not busy:
        assert time.monotonic() < deadline and worker.is_alive(), out
        busy = [w for w, keys in client.processing().items()
                if any(str(k).startswith("flexarm-tune-part") for k in keys)]  # fmt: skip
    os.kill(pids[busy[0]], signal.SIGKILL)
    worker.join(timeout=300)
    assert "error" not in out, out.get("error")
    assert_same_tuning(local, out["result"])
    client.wait_for_workers(2, timeout=60)
    assert pids[busy[0]] not in client.run(os.getpid).values()  # it was really killed


def test_an_unreachable_scheduler_fails_fast_with_a_clear_message(tmp_path, capsys) -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    started = time.monotonic()
    code = main(["bench", "run", "flexible_rest_to_rest", "--controllers", "pd", "--quick",
                 "--quiet", "-o", str(tmp_path / "x"), "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--connect-timeout", "2"])  # fmt: skip
    assert code != 0 and time.monotonic() - started < 30
    err = capsys.readouterr().err
    assert f"--scheduler: could not reach the Dask scheduler at tcp://127.0.0.1:{port}" in err
    assert not (tmp_path / "x").exists()


def test_importing_tuning_and_benchmarks_does_not_import_dask() -> None:
    code = (
        "import sys, flexarm, flexarm.tune, flexarm.bench, flexarm.cli.bench\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\n"
        "assert not bad, bad\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
