"""The flexible link's lane kernels at each SIMD level, per mode count (not a test).

The single link of `rollout_flexible.py` (1 % damping, hub PD law) with 1..8 modes, N = 256
rollouts, RK4 at its stable step over 0.2 s, final states only, one thread. Each level runs in
its own process (`FLEXARM_SIMD` is read once per process); the levels alternate, `--repeat`
rounds, so a change of the machine's load falls on every level alike. The time is the
process's CPU time (`time.process_time`, one thread working), not wall time: on a machine
shared with other work the CPU time of a single-threaded batch is far steadier than its wall
time (cache and memory contention still enter). The final states of every level are compared
bit for bit.

Prints M steps per CPU second for each level and mode count (best of the rounds) and the ratio
of each level to AVX2, the flexible link's default level.

Usage: python benchmarks/simd_levels_flexible.py [--repeat 3] [--modes 1 2 ... 8]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time

import numpy as np

LEVELS = ("baseline", "avx2", "avx512")
BATCH, SIM_TIME = 256, 0.2


def worker(modes: list[int]) -> None:
    """Runs in a child process at the level `FLEXARM_SIMD` names; prints one JSON line."""
    import flexarm as fa

    out = {"level": fa.build_info()["simd_level"], "runs": {}}
    for m in modes:
        model = fa.FlexibleLink(
            length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1,
            tip_mass=0.1, modes=m, damping_ratio=0.01,
        )  # fmt: skip
        dt = min(0.002, 2.5 / float(model.natural_frequencies().max()))
        steps = int(np.ceil(SIM_TIME / dt))
        x0 = np.zeros((BATCH, model.nx))
        x0[:, 0] = np.random.default_rng(1).uniform(-0.3, 0.3, BATCH)
        gain = np.zeros((1, model.nx))
        gain[0, 0], gain[0, model.nq] = 2.0, 0.5
        x_ref = np.zeros(model.nx)
        x_ref[0] = 0.5
        ctrl = fa.controllers.StateFeedback(gain, x_ref=x_ref)
        fa.rollout(model, ctrl, x0, dt=dt, steps=steps, record_every=0, threads=1)  # warm-up
        start = time.process_time()
        res = fa.rollout(model, ctrl, x0, dt=dt, steps=steps, record_every=0, threads=1)
        cpu = time.process_time() - start
        digest = hashlib.sha256(np.ascontiguousarray(res.x_final).tobytes()).hexdigest()
        out["runs"][str(m)] = {"steps_per_cpu_s": BATCH * steps / cpu, "digest": digest}
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", type=int, nargs="+", default=list(range(1, 9)))
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.modes)
        return
    best: dict[str, dict[int, float]] = {lv: {} for lv in LEVELS}
    digests: dict[int, set[str]] = {m: set() for m in args.modes}
    used: dict[str, str] = {}
    for _ in range(args.repeat):
        for level in LEVELS:
            env = {**os.environ, "FLEXARM_SIMD": level}
            cmd = [sys.executable, __file__, "--worker", "--modes", *map(str, args.modes)]
            line = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            data = json.loads(line.stdout.strip().splitlines()[-1])
            used[level] = data["level"]
            for m, run in data["runs"].items():
                m = int(m)
                best[level][m] = max(best[level].get(m, 0.0), run["steps_per_cpu_s"])
                digests[m].add(run["digest"])
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"N = {BATCH}, {SIM_TIME} s simulated, RK4, one thread, best of {args.repeat} "
          f"alternating rounds; load average {load}")  # fmt: skip
    print("levels in use: " + ", ".join(f"{k} -> {v}" for k, v in used.items()))
    header = f"{'modes':>5}" + "".join(f"{lv + ' M/s':>14}" for lv in LEVELS)
    header += "".join(f"{lv + '/avx2':>15}" for lv in LEVELS if lv != "avx2") + f"{'bits':>11}"
    print(header)
    print("-" * len(header))
    for m in args.modes:
        row = f"{m:>5}" + "".join(f"{best[lv][m] / 1e6:>14.2f}" for lv in LEVELS)
        row += "".join(f"{best[lv][m] / best['avx2'][m]:>15.2f}" for lv in LEVELS if lv != "avx2")
        row += f"{'identical' if len(digests[m]) == 1 else 'DIFFER':>11}"
        print(row)


if __name__ == "__main__":
    main()
