"""`flexarm rollout` on a real two-process Dask LocalCluster: the same files as a local run,
bit for bit; a worker killed mid-run; Ctrl-C then `--resume`; an unreachable scheduler."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import LONG_DASK as LONG
from helpers import SWEEP, default_sigint, flexarm_cmd, run_cli

from flexarm.cli.spec import SpecError, spec_digest, tomllib, validate

pytest.importorskip("distributed")


def assert_same_results(a, b):
    """Every array of the two `.npz` files and every column of the two Parquet tables equal
    bit for bit (the metadata may differ: it records how the run was made)."""
    with np.load(a) as x, np.load(b) as y:
        assert set(x.files) == set(y.files)
        for k in x.files:
            if k != "metadata":
                assert x[k].dtype == y[k].dtype and x[k].tobytes() == y[k].tobytes(), k
    ta = pq.read_table(a.with_name(a.stem + ".metrics.parquet"))
    tb = pq.read_table(b.with_name(b.stem + ".metrics.parquet"))
    assert ta.column_names == tb.column_names
    for name in ta.column_names:
        x, y = (t[name].to_numpy(zero_copy_only=False) for t in (ta, tb))
        if x.dtype.kind == "f":  # NaN (no settling) equals NaN here
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
        else:
            assert list(x) == list(y), name


@pytest.fixture(scope="module")
def local_runs(tmp_path_factory):
    """Each spec run once the ordinary way (local backend): the reference results."""
    folder = tmp_path_factory.mktemp("local")
    out = {}
    for name, text in (("sweep", SWEEP), ("long", LONG)):
        spec = folder / f"{name}.toml"
        spec.write_text(text)
        done = run_cli("rollout", spec, "-o", folder / f"{name}.npz", "--quiet")
        assert done.returncode == 0, done.stderr
        out[name] = folder / f"{name}.npz"
    return out


def finished_chunks(parts):
    try:
        return json.loads((parts / "manifest.json").read_text())["done"]
    except (OSError, ValueError):
        return []


def start_long_run(tmp_path, address, *extra):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    out = tmp_path / "long.npz"
    proc = subprocess.Popen(
        flexarm_cmd("rollout", spec, "-o", out, "--scheduler", address, *extra),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
    )  # fmt: skip
    parts = tmp_path / "long.npz.parts"
    deadline = time.monotonic() + 120
    while not finished_chunks(parts):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    return spec, out, parts, proc


def test_dask_sweep_equals_local_bit_for_bit(cluster, local_runs, tmp_path):
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP)
    out = tmp_path / "sweep.npz"
    done = run_cli("rollout", spec, "-o", out, "--scheduler", cluster.scheduler_address)
    assert done.returncode == 0, done.stderr
    assert_same_results(local_runs["sweep"], out)
    assert not (tmp_path / "sweep.npz.parts").exists()

    # The same with backend = "dask" and the scheduler given in the spec, as one task (the
    # batch in one chunk: no part files): chunking does not change the results either.
    spec.write_text(SWEEP.replace("chunk = 5", f"chunk = 100\nbackend = \"dask\"\n"
                                  f"scheduler = \"{cluster.scheduler_address}\""))  # fmt: skip
    again = run_cli("rollout", spec, "-o", tmp_path / "spec.npz", "--quiet")
    assert again.returncode == 0, again.stderr
    assert_same_results(local_runs["sweep"], tmp_path / "spec.npz")


def test_killed_worker_is_replaced_and_the_run_completes_equal(
    cluster, client, local_runs, tmp_path
):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    out = tmp_path / "long.npz"
    pids = client.run(os.getpid)
    proc = subprocess.Popen(
        flexarm_cmd("rollout", spec, "-o", out, "--scheduler", cluster.scheduler_address),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
    )  # fmt: skip
    # Kill (SIGKILL) a worker process as soon as it runs a chunk: the task is lost with it, and
    # the scheduler has to run it again elsewhere (on the other worker, or on the replacement
    # the nanny starts).
    deadline = time.monotonic() + 120
    busy: list[str] = []
    while not busy:
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        busy = [w for w, keys in client.processing().items()
                if any(str(k).startswith("flexarm-rollout-chunk") for k in keys)]  # fmt: skip
    os.kill(pids[busy[0]], signal.SIGKILL)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert_same_results(local_runs["long"], out)
    client.wait_for_workers(2, timeout=60)
    assert pids[busy[0]] not in client.run(os.getpid).values()  # it was really killed


def test_sigint_then_resume_on_dask_equals_local(cluster, client, local_runs, tmp_path):
    spec, out, parts, proc = start_long_run(tmp_path, cluster.scheduler_address)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    # The message says what was kept and how to finish (issue 18), counted from the manifest.
    said = re.fullmatch(
        r"flexarm: interrupted; kept (\d+) of 16 chunks \((\d+) of \d+ rollouts\) in "
        r".*\.parts: run the same command with --resume to finish",
        stderr.strip().splitlines()[-1],
    )
    assert said, stderr
    assert not out.exists()
    done = finished_chunks(parts)
    assert int(said[1]) == len(done)
    assert 1 <= len(done) < 16, "the run was not interrupted in the middle"
    # Nothing of the interrupted run keeps running on the cluster.
    deadline = time.monotonic() + 30
    while any(client.processing().values()):
        assert time.monotonic() < deadline
        time.sleep(0.05)

    resumed = run_cli("rollout", spec, "-o", out, "--resume", "--scheduler",
                      cluster.scheduler_address)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {len(done)} of 16 chunks already done" in resumed.stderr
    assert_same_results(local_runs["long"], out)


def test_dask_local_cluster_from_the_command_line(local_runs, tmp_path):
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP)
    done = run_cli("rollout", spec, "-o", tmp_path / "s.npz", "--dask-local", "2", "--quiet")
    assert done.returncode == 0, done.stderr
    assert_same_results(local_runs["sweep"], tmp_path / "s.npz")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_fast_with_a_clear_message(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.replace("[execution]", f"[execution]\nbackend = \"dask\"\n"
                                  f"scheduler = \"{address}\"\nconnect_timeout = 2"))  # fmt: skip
    start = time.monotonic()
    done = run_cli("rollout", spec, "-o", tmp_path / "x.npz", timeout=60)
    assert time.monotonic() - start < 45
    assert done.returncode == 2, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(f"flexarm: error: {spec}: key 'execution.scheduler': could not "
                           f"reach the Dask scheduler at {address} within 2 s")  # fmt: skip
    assert not list(tmp_path.glob("x.*"))

    flag = run_cli("rollout", spec, "-o", tmp_path / "x.npz", "--scheduler", address,
                   timeout=60)  # fmt: skip
    assert (
        flag.returncode == 2
        and f"--scheduler: could not reach the Dask scheduler at {address}" in flag.stderr
    )


def test_dask_backend_without_a_scheduler_is_a_usage_error(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(SWEEP.replace("chunk = 5", 'backend = "dask"'))
    done = run_cli("rollout", spec, "-o", tmp_path / "bad.npz")
    assert done.returncode == 2, done.stderr
    assert f"{spec}: key 'execution.backend': \"dask\" needs a scheduler" in done.stderr


@pytest.mark.parametrize(
    ("execution", "message"),
    [
        (
            'scheduler = "tcp://a:1"\nlocal_workers = 2',
            "key 'execution.local_workers': give either 'scheduler'",
        ),
        ('backend = "slurm"', 'key \'execution.backend\': expected one of "local", "dask"'),
        ("chunk = 0", "key 'execution.chunk': expected an integer >= 1, got 0"),
        ("retries = -1", "key 'execution.retries': expected an integer >= 0"),
        ("connect_timeout = 0", "key 'execution.connect_timeout': expected a number > 0"),
        ("nodes = 4", "key 'execution.nodes'"),
        ("chunk = 5\n[output]\nchunk = 4", "key 'execution.chunk': 5 differs from output.chunk"),
    ],
)
def test_bad_execution_section_names_the_key(execution, message):
    with pytest.raises(SpecError) as info:
        validate(tomllib.loads(SWEEP.replace("chunk = 5", execution)))
    assert message in str(info.value)


def test_execution_section_defaults_and_chunk():
    spec = validate(tomllib.loads(SWEEP))
    assert spec["execution"] == {
        "backend": "local", "scheduler": None, "local_workers": None, "chunk": 5,
        "retries": 2, "connect_timeout": 10.0,
    }  # fmt: skip
    assert spec["output"]["chunk"] == 5  # a task writes one part file
    plain = validate(tomllib.loads(SWEEP.replace("chunk = 5", "")))
    assert plain["execution"]["chunk"] == plain["output"]["chunk"] == 1024
    # Where a run happens is not part of what it is: --resume works across backends.
    dask = validate(tomllib.loads(SWEEP.replace("chunk = 5", 'chunk = 5\nbackend = "dask"')))
    assert spec_digest(dask) == spec_digest(spec)
