"""Reliability: interrupts, property tests, and a bounded fuzz of the entry points.

Nothing here may crash the interpreter: every bad input must end as a Python exception of a
documented class (ValueError, TypeError, MemoryError) or as a flagged rollout status.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from helpers import assert_status_matches_records
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexarm as fa
from flexarm.rollout import INTEGRATORS

PROPERTY = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,  # reproducible in CI; the seed is the test's name
    suppress_health_check=[HealthCheck.too_slow],
)

positive = st.floats(min_value=0.05, max_value=20.0)
non_negative = st.floats(min_value=0.0, max_value=5.0)


@st.composite
def two_link_params(draw) -> dict:
    l1, l2 = draw(positive), draw(positive)
    return dict(
        m1=draw(positive),
        m2=draw(positive),
        l1=l1,
        l2=l2,
        lc1=draw(st.floats(min_value=0.05, max_value=1.0)) * l1,
        lc2=draw(st.floats(min_value=0.05, max_value=1.0)) * l2,
        I1=draw(non_negative),
        I2=draw(non_negative),
        gravity=(0.0, -draw(st.floats(min_value=0.0, max_value=20.0))),
        actuated=draw(st.sampled_from([(False, True), (True, False), (True, True)])),
    )


@PROPERTY
@given(two_link_params(), st.floats(-10, 10), st.floats(-10, 10))
def test_mass_matrix_is_spd_for_valid_parameters(params, th1, th2) -> None:
    model = fa.TwoLinkArm(**params)
    m = model.mass_matrix([th1, th2])
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0


@PROPERTY
@given(two_link_params(), st.lists(st.floats(-2, 2), min_size=4, max_size=4))
def test_energy_is_conserved_without_input_and_friction(params, x0) -> None:
    model = fa.TwoLinkArm(**params)
    x0 = np.array(x0)
    res = fa.rollout(
        model,
        fa.controllers.ZeroInput(),
        x0,
        dt=1e-3,
        steps=2000,
        integrator="dopri5",
        rtol=1e-10,
        atol=1e-12,
        record_every=0,
    )
    assert res.ok.all()
    e0, e1 = sum(model.energy(x0)), sum(model.energy(res.x_final[0]))
    kinetic, potential = model.energy(x0)
    # Scale: the energy exchanged in the motion, at least the potential energy range
    # 2 g (m1 lc1 + m2 (l1 + lc2)); Dormand-Prince at rtol 1e-10 keeps drift near 1e-9 of it.
    p = model.params.resolved()
    g = abs(p["gravity"][1])
    scale = abs(kinetic) + 2 * g * (p["m1"] * p["lc1"] + p["m2"] * (p["l1"] + p["lc2"])) + 1e-3
    assert abs(e1 - e0) <= 1e-7 * scale


@PROPERTY
@given(two_link_params(), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_batch_equals_rollouts_run_one_by_one(params, n, seed) -> None:
    model = fa.TwoLinkArm(**params)
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, (n, 4))
    u = rng.normal(0, 1, (n, 50, model.nu))
    batch = fa.rollout(model, fa.controllers.OpenLoop(u), x0, dt=0.01, steps=50)
    for i in range(n):
        one = fa.rollout(model, fa.controllers.OpenLoop(u[i : i + 1]), x0[i], dt=0.01, steps=50)
        assert one.x.tobytes() == batch.x[i : i + 1].tobytes()


# A bounded fuzz of the model constructor and of rollout settings: anything goes in, and only
# documented exceptions may come out.
wild_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, float("nan"), float("inf")]),
)
wild_values = st.one_of(
    wild_floats, st.integers(-5, 5), st.none(), st.text(max_size=3), st.booleans()
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    st.dictionaries(
        st.sampled_from(["m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "b1", "b2"]),
        wild_values,
        max_size=5,
    )
)
def test_fuzz_two_link_constructor(kwargs) -> None:
    try:
        model = fa.TwoLinkArm(**kwargs)
    except (ValueError, TypeError):
        return
    # Whatever was accepted simulates without crashing and flags trouble per rollout.
    res = fa.rollout(
        model, fa.controllers.ZeroInput(), np.array([0.5, 0.5, 0.0, 0.0]), dt=0.01, steps=20
    )
    assert res.status[0] in fa.STATUS_NAMES
    assert_status_matches_records(res, 20)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    dt=wild_values,
    steps=st.one_of(st.integers(-3, 40), wild_values),
    record_every=st.one_of(st.integers(-2, 5), wild_values),
    control_every=st.one_of(st.integers(-2, 5), wild_values),
    integrator=st.one_of(st.sampled_from(list(INTEGRATORS)), st.text(max_size=6)),
    x0=st.one_of(
        st.lists(wild_floats, min_size=0, max_size=6), st.just([[0.1, 0.0, 0.0, 0.0]] * 3)
    ),
)
def test_fuzz_rollout_settings(dt, steps, record_every, control_every, integrator, x0) -> None:
    model = fa.Acrobot.seed()
    try:
        res = fa.rollout(
            model, fa.controllers.ZeroInput(), x0, dt=dt, steps=steps,
            record_every=record_every, control_every=control_every, integrator=integrator,
        )  # fmt: skip
    except (ValueError, TypeError, MemoryError):
        return
    assert np.isfinite(res.x_final).all() or not res.ok.all()


INTERRUPT_SCRIPT = textwrap.dedent(
    """
    import sys, time, numpy as np, flexarm as fa
    model = fa.Acrobot.seed()
    x0 = np.tile(model.hanging() + [1.0, 0.5, 0.0, 0.0], ({n}, 1))
    print("start", flush=True)
    try:
        fa.rollout(model, {controller}, x0, dt=1e-3, steps=10_000_000, record_every=0)
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), flush=True)
    """
)


@pytest.mark.parametrize(
    ("n", "controller"),
    [
        (4096, "fa.controllers.ZeroInput()"),
        (64, "fa.controllers.Callback(lambda t, x: np.zeros((x.shape[0], 1)))"),
    ],
    ids=["native", "callback"],
)
def test_ctrl_c_interrupts_a_long_batch(n, controller) -> None:
    # The batch would take minutes; SIGINT must end it with KeyboardInterrupt promptly. The
    # bound (20 s) is generous for a loaded machine; the measured latency is ~20-50 ms.
    code = INTERRUPT_SCRIPT.format(n=n, controller=controller)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "start"
    time.sleep(0.5)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    words = out.split()
    assert words[0] == "interrupted", out
    # Loose on purpose (a loaded 2-core machine); benchmarks/interrupt_latency.py measures
    # the milliseconds (target <= 50 ms).
    assert float(words[1]) - sent < 1.0


def test_non_finite_input_is_flagged_at_its_step() -> None:
    # Open-loop arrays are checked up front; a callback that returns inf stops its rollout as
    # non_finite at that control step: the engine never returns NaN under an ok status.
    model = fa.Acrobot.seed()
    u = np.zeros((1, 10, 1))
    u[0, 4] = np.inf
    with pytest.raises(ValueError, match=r"u\[0, 4, 0\] = inf is invalid: expected a finite"):
        fa.controllers.OpenLoop(u)
    res = fa.rollout(
        model,
        fa.controllers.Callback(lambda t, x: np.full((1, 1), np.inf if t > 0.03 else 0.0)),
        model.hanging(),
        dt=0.01,
        steps=10,
    )
    assert res.status[0] == "non_finite" and res.fail_step[0] == 4
    assert math.isnan(res.x[0, 5, 0]) and np.isfinite(res.x[0, :4]).all()


def test_summary_mode_runs_in_constant_memory() -> None:
    # Summary mode keeps x0 and x_final only, so peak memory does not grow with the number of
    # steps. 20 000 rollouts for 10 and then 1000 steps: recording the second would need
    # 20000 * 1001 * 5 * 8 B = 800 MB more; the child's peak RSS may grow by at most 50 MB.
    code = textwrap.dedent(
        """
        import resource, numpy as np, flexarm as fa
        m = fa.Acrobot.seed()
        x0 = np.tile(m.hanging() + [0.3, 0.1, 0.0, 0.0], (20_000, 1))
        peaks = []
        for steps in (10, 1000):
            res = fa.rollout(m, fa.controllers.ZeroInput(), x0, dt=0.005, steps=steps,
                             record_every=0)
            assert res.ok.all() and res.x.shape == (20_000, 0, 4)
            peaks.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        print(*peaks)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    short, long = (int(v) for v in out.stdout.split())
    assert long - short < 50 * 1024, f"peak RSS grew by {(long - short) / 1024:.0f} MiB"
