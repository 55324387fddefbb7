"""Ctrl-C latency of `fa.rollout` (issue 13 item 3; not a test: timings are never asserted).

Each case starts a batch in a child process, sends it SIGINT once it is running, and measures
the time from the signal to the `KeyboardInterrupt` reaching Python (inside the child, so
process start-up is not counted). Cases: a large record (205 MB and 820 MB recorded: no NaN
fill of a cancelled batch any more), a long control period (`control_every = 10**7`: the
engine polls the cancel flag every step, not once per period) with a native controller, with
a Python callback and on the 4-lane SIMD path, and summary mode. Target: <= 50 ms each.

Usage: python benchmarks/interrupt_latency.py [--repeat R] [--quick]
(`--quick`: small records, one repeat, to check the script runs.)
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import textwrap

CHILD = """
import os, signal, sys, threading, time
import numpy as np
import flexarm as fa
C = fa.controllers
a = fa.Acrobot.seed()
case, delay = sys.argv[1], float(sys.argv[5])
n, steps, every = (int(v) for v in sys.argv[2:5])
record_every = int(sys.argv[6])
x0 = np.tile(a.upright(), (n, 1)) + 0.01
ctrl = {
    "native": C.ZeroInput(),
    "callback": C.Callback(lambda t, x: np.zeros((len(x), 1))),
    "simd": C.StateFeedback(np.zeros((1, 4))),
}[case]
sent = []
def fire():
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
threading.Timer(delay, fire).start()
try:
    fa.rollout(a, ctrl, x0, dt=1e-4, steps=steps, control_every=every,
               record_every=record_every, threads=2)
    print("finished before the interrupt")
except KeyboardInterrupt:
    print(time.perf_counter() - sent[0])
"""

# (label, controller, N, steps, control_every, delay before SIGINT in s, record_every)
CASES = [
    ("205 MB recorded", "native", 16, 320_000, 1, 0.3, 1),
    ("820 MB recorded", "native", 64, 320_000, 1, 0.6, 1),
    ("control_every = 10**7, native", "native", 4, 10**9, 10**7, 0.5, 0),
    ("control_every = 10**7, callback", "callback", 4, 10**9, 10**7, 0.5, 0),
    ("control_every = 10**7, SIMD lanes", "simd", 8, 10**9, 10**7, 0.5, 0),
    ("summary mode, 4096 rollouts", "native", 4096, 10**7, 1, 0.5, 0),
]
QUICK = [(label, c, min(n, 16), min(s, 40_000) if e == 1 else s, e, 0.3, r)
         for label, c, n, s, e, _, r in CASES]  # fmt: skip


def measure(case: str, n: int, steps: int, every: int, delay: float, record: int) -> float | None:
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(CHILD), case, str(n), str(steps), str(every),
         str(delay), str(record)],
        capture_output=True, text=True, timeout=300,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    try:
        return float(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        print(proc.stdout, proc.stderr, file=sys.stderr)
        return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    cases, repeat = (QUICK, 1) if args.quick else (CASES, args.repeat)
    rows = []
    for label, case, n, steps, every, delay, record in cases:
        times = [measure(case, n, steps, every, delay, record) for _ in range(repeat)]
        good = [t for t in times if t is not None]
        worst = max(good) if good else float("nan")
        rows.append({"case": label, "worst_ms": round(worst * 1e3, 1),
                     "all_ms": [round(t * 1e3, 1) for t in good]})  # fmt: skip
        each = ", ".join(f"{t * 1e3:.1f}" for t in good)
        print(f"{label:40s} worst {worst * 1e3:7.1f} ms  ({each})")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
