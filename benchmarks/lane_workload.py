"""One lane-path batch, repeated, to be counted from outside (not a test: nothing is asserted).

For `perf stat -e page-faults,task-clock` (or `valgrind --tool=callgrind` on a build without
AVX-512), whose counts do not depend on the machine's load as wall time does:

    perf stat -e page-faults,task-clock python benchmarks/lane_workload.py acrobot --repeat 3
    FLEXARM_SIMD=avx2 perf stat -e task-clock python benchmarks/lane_workload.py link3

Workloads: `acrobot` (the seed Acrobot under LQR, RK4, dt = 2 ms, 2500 steps, N = 4096,
every step recorded: 410 MB of records, as `rollout_acrobot.py`), `link3` / `link8` (the
single flexible link with 3 / 8 modes under hub PD, RK4, 1 s, N = 256, final states only, as
`rollout_flexible.py`'s side-by-side rows). Prints the wall time of each repeat and the SIMD
level; subtract a run with `--repeat 0` (imports and set-up only) to count the batches alone.

Usage: python benchmarks/lane_workload.py {acrobot,link3,link8} [--repeat R] [--threads T]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import flexarm as fa

sys.path.insert(0, str(Path(__file__).parent))
import rollout_acrobot as acrobot  # noqa: E402
import rollout_flexible as flexible  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("workload", choices=["acrobot", "link3", "link8"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    if args.workload == "acrobot":
        model, ctrl, _, x_up = acrobot.problem()
        x0 = acrobot.initial_states(4096, x_up)
        kwargs = {"dt": acrobot.DT, "steps": acrobot.STEPS}
    else:
        model = flexible.single_link(3 if args.workload == "link3" else 8)
        ctrl = flexible.pd(model)
        dt = min(flexible.DT_CONTROL, 2.5 / float(model.natural_frequencies().max()))
        x0 = np.zeros((flexible.SIDE_BY_SIDE_BATCH, model.nx))
        x0[:, 0] = np.random.default_rng(1).uniform(-0.3, 0.3, len(x0))
        kwargs = {"dt": dt, "steps": int(np.ceil(flexible.T_END / dt)), "record_every": 0}
    for _ in range(args.repeat):
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, threads=args.threads, **kwargs)
        print(f"{args.workload}: {time.perf_counter() - start:.3f} s", flush=True)
        del res
    print(f"simd level {fa.build_info()['simd_level']}, threads {args.threads}")


if __name__ == "__main__":
    main()
