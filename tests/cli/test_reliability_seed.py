"""Random initial conditions and sweeps from the command line depend on the seeds only (issue 6):
not on the thread count, the chunking of the output, or repeated runs; another seed gives other
states. `test_examples.py` already recomputes `x0` from `default_rng(seed)` for the shipped
examples (all rigid); this covers a flexible link with random initial states and a random
sweep, run three ways."""

from __future__ import annotations

import numpy as np
from helpers import run_cli

from flexarm._io import load_npz

SPEC = """
[model]
preset = "flexible_link.classic"

[reference]
state = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[controller]
kind = "state_feedback"
K = [[4.0, 0.0, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0]]
u_max = 5.0
wrap_angles = false

[simulation]
integrator = "rk4"
dt = 0.001
duration = 0.5
record_every = 10

[initial]
kind = "uniform"
center = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
half_width = [0.1, 0.001, 0.0005, 0.0001, 0.1, 0.0, 0.0, 0.0]
n = 6
seed = {seed}

[sweep]
parameter = "tip_mass"
kind = "uniform"
low = 0.05
high = 0.3
n = 3
seed = 11

[output]
chunk = {chunk}
"""


def run(tmp_path, name, seed=4, chunk=1024, threads="2"):
    spec = tmp_path / f"{name}.toml"
    spec.write_text(SPEC.format(seed=seed, chunk=chunk))
    out = tmp_path / f"{name}.npz"
    proc = run_cli("rollout", spec, "-o", out, "--threads", threads, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return load_npz(out)[0]


def test_random_initial_states_depend_on_the_seed_only(tmp_path) -> None:
    a = run(tmp_path, "a", threads="1")
    b = run(tmp_path, "b", threads="2", chunk=4)
    c = run(tmp_path, "c", threads="2")
    for key in ("x0", "x", "u", "x_final", "status", "sweep_values"):
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key
        assert a[key].tobytes() == c[key].tobytes(), key
    # x0 = center + U(-1, 1) * half_width from default_rng(seed), repeated for each of the three
    # swept payloads (drawn from their own seed).
    half = np.array([0.1, 0.001, 0.0005, 0.0001, 0.1, 0.0, 0.0, 0.0])
    x0 = np.random.default_rng(4).uniform(-1.0, 1.0, (6, 8)) * half
    assert np.array_equal(a["x0"], np.tile(x0, (3, 1)))
    masses = np.random.default_rng(11).uniform(0.05, 0.3, 3)
    assert np.array_equal(a["sweep_values"], np.repeat(masses, 6))
    assert a["x0"].shape == (18, 8) and np.isfinite(a["x_final"]).all()
    other = run(tmp_path, "other", seed=5)
    assert not np.array_equal(other["x0"], a["x0"])
    assert np.array_equal(other["sweep_values"], a["sweep_values"])
