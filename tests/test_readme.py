"""The README's commands work as printed: its Python block and its command-line block run, line
for line as written, in a fresh temporary folder that holds only links to the repository's
`examples/` and to the built `.venv` (a newcomer's checkout after `make demo`), and each
command writes what it says. The two `make` commands of the first block are the set-up and
the whole suite itself: they are checked to exist (`make -n`), `flexarm demo` (what
`make demo` runs after set-up) is run by the command-line block."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _checkout(tmp_path: Path) -> Path:
    """A folder like the repository root for the README's relative paths: `examples/` and a
    `.venv` whose `bin/` holds the built package's interpreter and the `flexarm` command."""
    work = tmp_path / "checkout"
    (work / ".venv" / "bin").mkdir(parents=True)
    (work / "examples").symlink_to(ROOT / "examples")
    bindir = Path(sys.executable).parent
    python = work / ".venv" / "bin" / "python"
    python.symlink_to(sys.executable)
    flexarm = bindir / "flexarm"
    if flexarm.is_file():
        (work / ".venv" / "bin" / "flexarm").symlink_to(flexarm)
    (work / ".venv" / "bin" / "activate").write_text(
        f'export PATH="{bindir}:$PATH"\n'  # what the venv's activate script does for PATH
    )
    return work


def test_the_make_targets_exist():
    (block,) = [b for b in blocks("sh") if "make demo" in b]
    for line in block.splitlines():
        target = line.split("#")[0].split()[1]
        assert subprocess.run(["make", "-n", target], cwd=ROOT, capture_output=True).returncode == 0
    assert (
        subprocess.run(["make", "-n", "test-quick"], cwd=ROOT, capture_output=True).returncode == 0
    )


def test_python_block_runs_as_printed(tmp_path):
    (code,) = [b for b in blocks("python") if "fa.rollout(" in b]
    work = _checkout(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=work, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert "RolloutResult: 1024 rollouts" in proc.stdout
    assert (work / "run.npz").is_file()


def test_command_line_block_runs_as_printed(tmp_path):
    (block,) = [b for b in blocks("sh") if "flexarm demo" in b and "make" not in b]
    work = _checkout(tmp_path)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run(
        ["bash", "-e", "-c", block], cwd=work, capture_output=True, text=True, env=env, timeout=900
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    out = proc.stdout
    assert re.search(r"^flexarm \d+\.\d+", out, flags=re.M)
    assert "converged (|x - x_up| < 1e-3 at 5 s): 1024 / 1024" in out
    assert re.search(r"million steps/s on \d+ thread\(s\), build for \w+", out)
    for path in (
        "flexarm-out/demo.npz",
        "flexarm-out/demo.png",
        "out/run.npz",
        "out/run.metrics.parquet",
        "out/run.png",
        "out/overview.png",
        "out/arm.gif",
        "out/demo.png",
    ):
        assert (work / path).stat().st_size > 1000, path
        assert f"wrote {path}" in out or path.endswith(("parquet", "demo.png", "run.png")), path
    # What the demo needs, not every step: about 4 MB for 1024 rollouts (94 MB before).
    assert (work / "flexarm-out/demo.npz").stat().st_size < 8e6
    # analyze --json printed one JSON report (the first of the two analyses).
    start = out.index("{\n")
    report, _ = json.JSONDecoder().raw_decode(out[start:])
    zeros = sorted(z[0] for z in report["channels"][0]["zeros"])
    np.testing.assert_allclose(zeros, [-np.sqrt(80 / 12), np.sqrt(80 / 12)], rtol=1e-9)
    assert "flexarm analyze: flexarm-out/demo.npz: acrobot.seed" in out


def test_every_other_python_block_runs_as_printed(tmp_path):
    """The snippets of the later sections (the simulator's loop, ...) run as printed too. The
    Slurm recipe is the one exception: it needs a Slurm cluster and `dask-jobqueue`."""
    others = [b for b in blocks("python") if "fa.rollout(" not in b and "dask_jobqueue" not in b]
    assert others, "the README's simulator snippet is gone"
    work = _checkout(tmp_path)
    for code in others:
        proc = subprocess.run(
            [sys.executable, "-c", code], cwd=work, capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == 0, code + proc.stderr


def test_dask_block_runs_as_printed_on_a_local_cluster(tmp_path):
    """The Dask section's first command (`--dask-local 2`) on a small study; the second needs a
    running scheduler at `tcp://head:8786` and is the same code path with another address."""
    pytest = __import__("pytest")
    pytest.importorskip("distributed")
    (block,) = [b for b in blocks("sh") if "--dask-local" in b]
    line = block.splitlines()[0].split("#")[0].strip()
    work = _checkout(tmp_path)
    (work / "study.toml").write_text((ROOT / "examples" / "payload_sweep.toml").read_text())
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PATH=f"{Path(sys.executable).parent}:"
               + os.environ["PATH"])  # fmt: skip
    proc = subprocess.run(
        ["bash", "-e", "-c", line], cwd=work, capture_output=True, text=True, env=env, timeout=300
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]


def test_bench_commands_run_as_printed_with_quick(tmp_path):
    """The benchmark section's two commands, each exactly as printed (continuation lines
    joined as bash joins them) plus `--quick` (the README says so: the full runs take
    minutes), write every file `flexarm bench run` promises."""
    pytest = __import__("pytest")
    pytest.importorskip("cma")
    (block,) = [b for b in blocks("sh") if "flexarm bench run" in b]
    commands = [c.strip() for c in block.replace("\\\n", " ").splitlines() if c.strip()]
    assert len(commands) == 2 and all(c.startswith("flexarm bench run ") for c in commands)
    assert "add `--quick` to either" in README
    work = _checkout(tmp_path)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PATH=f"{Path(sys.executable).parent}:"
               + os.environ["PATH"])  # fmt: skip
    for command in commands:
        proc = subprocess.run(
            ["bash", "-e", "-c", command + " --quick"], cwd=work, capture_output=True,
            text=True, env=env, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 0, command + proc.stdout[-2000:] + proc.stderr[-2000:]
        assert proc.stdout.startswith("--quick: budget 16, seed 0, 4 training and 8 evaluation")
        out = work / command.split(" -o ")[1].split()[0]
        for name in ("rollouts.parquet", "summary.parquet", "summary.md", "tuning.json",
                     "metrics.png", "trajectories.png"):  # fmt: skip
            assert (out / name).stat().st_size > 100, (command, name)
        families = command.split("--controllers ")[1].split()[0].split(",")
        summary = (out / "summary.md").read_text()
        assert all(f"`{f}`" in summary or f in summary for f in families), summary
