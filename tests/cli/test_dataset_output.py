"""`[output] format = "dataset"` (a Parquet dataset of one file per chunk) and `[output]
keep_trajectories` (trajectories of selected rollouts only) against the default single-file
outputs of the same spec: the same rows, the same numbers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.dataset as pads
import pyarrow.parquet as pq
from helpers import SMALL

from flexarm._io import load_npz

# 8 rollouts in chunks of 3: three files, the last one short.
CHUNKED = SMALL + "\n[output]\nchunk = 3\n"


def _write(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_a_dataset_has_one_file_per_chunk_and_reads_as_the_single_table(cli, tmp_path):
    plain = _write(tmp_path, "plain", CHUNKED)
    data = _write(tmp_path, "data", CHUNKED + 'format = "dataset"\nkeep_trajectories = [6, 1]\n')
    a = cli("rollout", plain, "-o", tmp_path / "plain.npz", "--quiet")
    assert a.returncode == 0, a.stderr
    b = cli("rollout", data, "-o", tmp_path / "data.npz", "--quiet")
    assert b.returncode == 0, b.stderr
    folder = tmp_path / "data.metrics"
    assert f"wrote {tmp_path / 'data.npz'} and {folder}" in b.stdout
    assert not (tmp_path / "data.metrics.parquet").exists()
    assert not (tmp_path / "data.npz.parts").exists()
    files = sorted(p.name for p in folder.iterdir())
    assert files == ["chunk-00000.parquet", "chunk-00001.parquet", "chunk-00002.parquet"]
    assert [pq.read_metadata(folder / f).num_rows for f in files] == [3, 3, 2]

    single = pd.read_parquet(tmp_path / "plain.metrics.parquet")
    whole = pd.read_parquet(folder).sort_values("rollout", ignore_index=True)
    pd.testing.assert_frame_equal(whole, single)
    table = pads.dataset(folder, format="parquet").to_table()
    assert table.num_rows == 8 and table.schema.names == list(single.columns)

    full, _ = load_npz(tmp_path / "plain.npz")
    kept, _ = load_npz(tmp_path / "data.npz")
    assert list(kept["kept"]) == [6, 1]
    for key in ("x", "u", "y"):
        assert kept[key].tobytes() == full[key][[6, 1]].tobytes(), key
    for key in ("t", "x_final", "status", "fail_step", "x0"):
        assert np.array_equal(kept[key], full[key]), key

    # Run again over the dataset (replaced whole), then as a single file (the folder goes).
    again = cli("rollout", data, "-o", tmp_path / "data.npz", "--quiet")
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in folder.iterdir()) == files
    single_again = cli("rollout", plain, "-o", tmp_path / "data.npz", "--quiet")
    assert single_again.returncode == 0, single_again.stderr
    assert not folder.exists() and (tmp_path / "data.metrics.parquet").exists()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == [], leftovers


def test_keep_a_count_and_bad_keep_values(cli, tmp_path):
    spec = _write(tmp_path, "few", SMALL + "\n[output]\nkeep_trajectories = 2\n")
    out = cli("rollout", spec, "-o", tmp_path / "few.npz", "--quiet")
    assert out.returncode == 0, out.stderr
    arrays, _ = load_npz(tmp_path / "few.npz")
    assert list(arrays["kept"]) == [0, 1] and arrays["x"].shape[0] == 2
    assert (tmp_path / "few.metrics.parquet").exists()

    bad = _write(tmp_path, "bad", SMALL + "\n[output]\nkeep_trajectories = [1, 8]\n")
    out = cli("rollout", bad, "-o", tmp_path / "bad.npz", "--quiet")
    assert out.returncode == 2
    assert "output.keep_trajectories" in out.stderr and "rollout 8 does not exist" in out.stderr
    assert not (tmp_path / "bad.npz").exists()
    neg = _write(tmp_path, "neg", SMALL + "\n[output]\nkeep_trajectories = [1, -1]\n")
    out = cli("rollout", neg, "-o", tmp_path / "neg.npz", "--quiet")
    assert out.returncode == 2 and "keep_trajectories" in out.stderr
    assert "a list of distinct integers >= 0" in out.stderr
