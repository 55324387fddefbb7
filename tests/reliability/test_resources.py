"""Resource attacks (issue 13 items 1, 3, 4): a memory limit gives `MemoryError` naming the
sizes (never SIGABRT), Ctrl-C ends every kind of batch within 1 s (a loose, load-proof bound;
`benchmarks/interrupt_latency.py` measures the milliseconds), and the thread-pool cache stays
bounded."""

from __future__ import annotations

import sys

import pytest
from reliability_harness import Case, assert_all_survive, memory_cgroup, run_cases

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="rlimits and /proc are Linux")

BIG = "a = fa.Acrobot.seed()\nx0 = np.tile(a.upright(), (200000, 1))\n"

MEMORY = [
    # The reproducer: 8.6 GB of records under a 3 GiB address-space limit.
    Case(
        "native",
        BIG + "fa.rollout(a, C.ZeroInput(), x0, dt=0.002, steps=1340)",
        "MemoryError",
        ("GiB", "200000 rollouts", "1341 records"),
    ),
    Case(
        "callback",
        BIG + "fa.rollout(a, C.Callback(lambda t, x: np.zeros((len(x), 1))), "
        "x0, dt=0.002, steps=1340)",
        "MemoryError",
        ("GiB", "200000 rollouts"),
    ),
    # Past the up-front check (no limit passed): the allocation itself is refused, fallibly.
    Case(
        "allocation native",
        BIG + "fa._flexpy.rollout([a.native], C.ZeroInput().build(a), x0, dt=0.002, steps=1340)",
        "MemoryError",
        ("x (200000, 1341, 4)", "bytes", "refused"),
    ),
    Case(
        "allocation callback",
        BIG + "fa._flexpy.rollout([a.native], "
        "lambda t, x: np.zeros((len(x), 1)), x0, dt=0.002, steps=1340)",
        "MemoryError",
        ("(200000, 1341, 4)", "refused"),
    ),
    # The limit is the smallest of free memory and the rlimit: it reads below 3 GiB here.
    Case(
        "limit read",
        "from flexarm.rollout import available_memory\nresult = 0 < available_memory() < 3 * 2**30",
        None,
    ),
    # And a batch that fits still runs.
    Case(
        "small ok",
        "a = fa.Acrobot.seed()\nresult = fa.rollout(a, C.ZeroInput(), "
        "a.upright(), dt=0.01, steps=10).ok.all()",
        None,
    ),
]


def test_memory_limit_is_a_memory_error_not_an_abort() -> None:
    assert_all_survive(MEMORY, run_cases(MEMORY, max_bytes=3 * 2**30, timeout=300))


# Under a cgroup limit an allocation is not refused: the kernel charges pages when they are
# touched and the OOM killer ends the process (SIGKILL). Only the up-front check, which reads
# the cgroup's headroom, can turn too large a batch into a MemoryError, so the cases here are
# the ones that go through it (the fallible-allocation cases need an address-space limit).
CGROUP = [c for c in MEMORY if not c.name.startswith("allocation")]


def test_cgroup_memory_limit_is_a_memory_error_not_an_abort() -> None:
    with memory_cgroup(3 * 2**30) as cgroup:
        if cgroup is None:
            pytest.skip("this machine does not let the test create a memory cgroup")
        assert_all_survive(CGROUP, run_cases(CGROUP, cgroup=cgroup, timeout=300))


INTERRUPT = """
import os, signal, threading, time
def interrupted_after(run, delay=0.3):
    # SIGINT to ourselves while `run` is busy; the time from the signal to the
    # KeyboardInterrupt reaching us.
    sent = []
    def fire():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)
    timer = threading.Timer(delay, fire)
    timer.start()
    try:
        run()
    except KeyboardInterrupt:
        return time.perf_counter() - sent[0]
    finally:
        timer.cancel()
    raise AssertionError("the run ended before the interrupt")
a = fa.Acrobot.seed()
"""

CTRL_C = [
    Case(
        "long control period native",
        INTERRUPT
        + """
x0 = np.tile(a.upright(), (4, 1)) + 0.01
latency = interrupted_after(lambda: fa.rollout(a, C.ZeroInput(), x0, dt=1e-3,
    steps=10**9, control_every=10**7, record_every=0, threads=2))
result = latency < 1.0
""",
        None,
    ),
    Case(
        "long control period callback",
        INTERRUPT
        + """
x0 = np.tile(a.upright(), (4, 1)) + 0.01
latency = interrupted_after(lambda: fa.rollout(a, C.Callback(lambda t, x: np.zeros((4, 1))),
    x0, dt=1e-3, steps=10**9, control_every=10**7, record_every=0, threads=2))
result = latency < 1.0
""",
        None,
    ),
    Case(
        "large record",
        INTERRUPT
        + """
x0 = np.tile(a.upright(), (64, 1)) + 0.01
# 64 x 400001 x 5 x 8 B = 1 GB recorded: no NaN fill of it after the interrupt.
latency = interrupted_after(lambda: fa.rollout(a, C.ZeroInput(), x0, dt=1e-4, steps=400000,
    integrator="dopri5", threads=2), delay=0.5)
result = latency < 1.0
""",
        None,
    ),
    Case(
        "simd lanes",
        INTERRUPT
        + """
x0 = np.tile(a.upright(), (8, 1)) + 0.01
K = C.StateFeedback(np.zeros((1, 4)))
latency = interrupted_after(lambda: fa.rollout(a, K, x0, dt=1e-3, steps=10**9,
    control_every=10**7, record_every=0, threads=2))
result = latency < 1.0
""",
        None,
    ),
]


def test_ctrl_c_ends_every_kind_of_batch_within_a_second() -> None:
    assert_all_survive(CTRL_C, run_cases(CTRL_C, timeout=120))


POOLS = [
    Case(
        "bounded pools",
        """
def threads_now():
    for line in open("/proc/self/status"):
        if line.startswith("Threads:"):
            return int(line.split()[1])
a = fa.Acrobot.seed()
x0 = np.tile(a.upright(), (64, 1))
for t in range(1, 33):
    fa.rollout(a, C.ZeroInput(), x0, dt=0.01, steps=2000, threads=t)
# Unbounded, 1 + 2 + ... + 32 = 528 workers would live on; the cache keeps the last four
# sizes (29..32: 122 workers) and the others exit.
import time
time.sleep(0.5)
result = threads_now() < 200
""",
        None,
    ),
]


def test_thread_pools_are_bounded() -> None:
    assert_all_survive(POOLS, run_cases(POOLS, timeout=120))
