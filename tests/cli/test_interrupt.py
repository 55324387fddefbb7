"""Ctrl-C (SIGINT) during a chunked sweep leaves only complete files, and `--resume` finishes
the run with results equal, bit for bit, to an uninterrupted run."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import time

import numpy as np
import pyarrow.parquet as pq
from helpers import LONG, default_sigint, flexarm_cmd, run_cli

from flexarm._io import load_npz

N_CHUNKS = 12


def finished_chunks(parts):
    try:
        return json.loads((parts / "manifest.json").read_text())["done"]
    except (OSError, ValueError):  # not written yet (it is replaced atomically)
        return []


def all_files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_sigint_then_resume_equals_uninterrupted(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    out = tmp_path / "run.npz"
    parts = tmp_path / "run.npz.parts"

    proc = subprocess.Popen(
        flexarm_cmd("rollout", spec, "-o", out), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not finished_chunks(parts):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    # Issue 18: the message says what was kept and how to finish.
    last = stderr.strip().splitlines()[-1]
    said = re.fullmatch(
        r"flexarm: interrupted; kept (\d+) of 12 chunks \((\d+) of 48 rollouts\) in "
        r".*run\.npz\.parts: run the same command with --resume to finish",
        last,
    )
    assert said, last

    # Only complete files: no results, no temporaries, every listed part loads.
    names = all_files(tmp_path)
    assert "run.npz" not in names and "run.metrics.parquet" not in names
    assert not [n for n in names if n.endswith(".tmp") or "/." in n or n.startswith(".")], names
    manifest = json.loads((parts / "manifest.json").read_text())
    assert manifest["n_chunks"] == N_CHUNKS
    done = manifest["done"]
    assert 1 <= len(done) < N_CHUNKS, "the run was not interrupted in the middle"
    assert (int(said[1]), int(said[2])) == (len(done), 4 * len(done))
    # A chunk is finished once the manifest lists it; a part written just before the
    # interrupt but not yet listed is complete too, and is simply redone on --resume.
    on_disk = sorted(p.name for p in parts.glob("part-*.npz"))
    assert set(f"part-{i:05d}.npz" for i in done) <= set(on_disk)
    assert len(on_disk) <= len(done) + 1
    for name in on_disk:
        arrays, meta = load_npz(parts / name)
        assert arrays["x"].shape[0] == meta["hi"] - meta["lo"] == 4

    # Without --resume the command refuses to overwrite the parts.
    again = run_cli("rollout", spec, "-o", out)
    assert again.returncode == 2 and "pass --resume" in again.stderr
    assert manifest == json.loads((parts / "manifest.json").read_text())

    resumed = run_cli("rollout", spec, "-o", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {len(done)} of {N_CHUNKS} chunks already done" in resumed.stderr
    assert not parts.exists()

    fresh_out = tmp_path / "fresh.npz"
    fresh = run_cli("rollout", spec, "-o", fresh_out, "--threads", "1")
    assert fresh.returncode == 0, fresh.stderr

    a, meta_a = load_npz(out)
    b, meta_b = load_npz(fresh_out)
    assert sorted(a) == sorted(b)
    for key in a:
        nan = a[key].dtype.kind == "f"
        assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key], equal_nan=nan), key
    for key in ("command",):
        meta_a.pop(key), meta_b.pop(key)
    assert meta_a == meta_b
    ta = pq.read_table(tmp_path / "run.metrics.parquet")
    tb = pq.read_table(tmp_path / "fresh.metrics.parquet")
    assert ta.equals(tb)
    assert a["x"].shape[0] == 48


def test_resume_refuses_parts_of_another_spec(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    parts = tmp_path / "run.npz.parts"
    parts.mkdir()
    (parts / "manifest.json").write_text(json.dumps(
        {"spec_sha256": "0" * 64, "n_rollouts": 48, "chunk": 4, "n_chunks": 12, "done": [0]}
    ))  # fmt: skip
    proc = run_cli("rollout", spec, "-o", tmp_path / "run.npz", "--resume")
    assert proc.returncode == 2
    assert "was written for a different run (spec_sha256 differs)" in proc.stderr
    assert all_files(tmp_path) == ["long.toml", "run.npz.parts", "run.npz.parts/manifest.json"]
