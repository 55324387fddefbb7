"""Test helpers shared by several test modules."""

from __future__ import annotations

import numpy as np


def perturbed(x_eq: np.ndarray, n: int, angle: float, rate: float, seed: int) -> np.ndarray:
    """`n` states around `x_eq`: uniform angle and rate perturbations (rad, rad/s)."""
    rng = np.random.default_rng(seed)
    half = x_eq.shape[0] // 2
    return x_eq + np.hstack(
        [rng.uniform(-angle, angle, (n, half)), rng.uniform(-rate, rate, (n, half))]
    )


def assert_status_matches_records(res, steps: int) -> None:
    """The status says what the records show: an ok rollout is finite throughout and within
    the state bound; a failed one stopped at `fail_step`, with NaN records from there on and
    a finite last good state."""
    for i, status in enumerate(res.status):
        if status == "ok":
            assert res.fail_step[i] == -1
            assert np.isfinite(res.x[i]).all() and np.isfinite(res.u[i]).all()
            assert np.array_equal(res.x_final[i], res.x[i, -1])
        else:
            step = int(res.fail_step[i])
            assert 0 <= step <= steps
            first_nan = -(-step // res.record_every)
            assert np.isnan(res.x[i, first_nan:]).all()
            assert np.isfinite(res.x[i, :first_nan]).all()
            assert np.isfinite(res.x_final[i]).all()


def assert_fuzz_accepted(counts: dict[str, int]) -> None:
    """Every fuzzed target (`counts[name]` cases tried) had cases accepted
    (`counts[name + ' accepted']`): the path past validation was exercised, not only the
    refusals."""
    import pytest

    names = [k for k in counts if not k.endswith(" accepted")]
    if not names:
        pytest.skip("the fuzz tests did not run in this session")
    assert not [k for k in names if counts.get(k + " accepted", 0) == 0], counts


# ---------------------------------------------------------------------------------------------
# The command line: running the real command and the specs several test folders use.

import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def flexarm_cmd(*args: str | Path) -> list[str]:
    """The real command, `python -W error -m flexarm *args` (`-W error`: it must not emit
    warnings, from matplotlib, pyarrow or anywhere else)."""
    return [sys.executable, "-W", "error", "-m", "flexarm", *map(str, args)]


def default_sigint() -> None:
    # A child started from a shell's background job may inherit SIGINT ignored; the tests
    # that interrupt it need Python's usual KeyboardInterrupt.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_cli(*args: str | Path, cwd: Path | None = None, timeout: float = 300):
    """Runs `flexarm *args` in a subprocess; returns the CompletedProcess (text stdout and
    stderr)."""
    return subprocess.run(
        flexarm_cmd(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
        preexec_fn=default_sigint,
    )  # fmt: skip


def acrobot_lqr_spec(
    *, dt: float, steps: int, record_every: int, half_width: str, n: int, extra: str = ""
) -> str:
    """A spec of the seed Acrobot balanced by LQR at the upright from `n` uniform initial
    states (`half_width` a TOML list), with more sections in `extra` (a sweep, ...)."""
    return f"""
[model]
preset = "acrobot.seed"

[controller]
kind = "state_feedback"
lqr = {{ Q = [1.0, 1.0, 1.0, 1.0], R = [1.0] }}
equilibrium = "upright"

[simulation]
dt = {dt}
steps = {steps}
record_every = {record_every}

[initial]
kind = "uniform"
half_width = {half_width}
n = {n}
seed = 3
{extra}"""


SMALL = acrobot_lqr_spec(
    dt=0.002, steps=500, record_every=5, half_width="[0.05, 0.05, 0.1, 0.1]", n=8
)

_M2_SWEEP = """
[sweep]
parameter = "m2"
kind = "uniform"
low = 7.5
high = 8.5
n = {n}
seed = 5

[output]
chunk = 4
"""

# A sweep long enough to be interrupted: 12 chunks of 4 rollouts, each chunk ~0.15 s.
LONG = acrobot_lqr_spec(
    dt=0.001, steps=100000, record_every=1000, half_width="[0.02, 0.02, 0.05, 0.05]", n=4,
    extra=_M2_SWEEP.format(n=12),
)  # fmt: skip

# The same, shorter, for a Dask cluster: 16 chunks of 4 rollouts, each a fraction of a second.
LONG_DASK = acrobot_lqr_spec(
    dt=0.001, steps=40000, record_every=1000, half_width="[0.02, 0.02, 0.05, 0.05]", n=4,
    extra=_M2_SWEEP.format(n=16),
)  # fmt: skip

# A Monte Carlo sweep: 3 masses x 8 initial states in chunks of 5 (the last one short).
SWEEP = acrobot_lqr_spec(
    dt=0.002, steps=500, record_every=5, half_width="[0.05, 0.05, 0.1, 0.1]", n=8,
    extra='\n[sweep]\nparameter = "m2"\nvalues = [7.5, 8.0, 8.5]\n\n[execution]\nchunk = 5\n',
)  # fmt: skip

PASSIVE = """
[model]
preset = "acrobot.gymnasium"
b1 = 0.0

[controller]
kind = "zero"

[reference]
state = "hanging"

[simulation]
integrator = "rk4"
dt = 0.001
duration = 2.0
record_every = 10

[initial]
kind = "list"
states = [[0.5, 0.0, 0.0, 0.0], [1.0, -0.5, 0.0, 1.0], [2.5, 0.3, -1.0, 0.0]]
"""

# A short point-to-point move of the classic flexible link (computed torque along a shaped
# quintic), for the new controller and reference kinds.
FLEX = """
[model]
preset = "flexible_link.classic"

[reference]
kind = "quintic"
q0 = [0.0]
q1 = [1.0]
duration = 0.2
shaper = { kind = "zv", omega_n = 8.93, zeta = 0.05 }

[controller]
kind = "computed_torque"
kp = 400.0
kd = 40.0

[simulation]
dt = 0.001
steps = 300
record_every = 10

[initial]
kind = "list"
states = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
"""

# A two-link chain (flexible, then rigid), joint PD to a set point.
CHAIN = """
[model]
kind = "planar_chain"
gravity = [0.0, 0.0]

[[model.links]]
kind = "flexible"
length = 1.0
linear_density = 1.0
flexural_rigidity = 50.0
modes = 2
joint_inertia = 0.1

[[model.links]]
kind = "rigid"
mass = 0.5
length = 0.6

[reference]
state = [0.5, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[controller]
kind = "joint_pd"
natural_frequency = 5.0

[simulation]
dt = 0.001
steps = 300
record_every = 10

[initial]
kind = "list"
states = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
"""
