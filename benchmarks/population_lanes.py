"""A tuning generation on the SIMD lane path against the scalar path, in one run (not a test:
timings are never asserted).

One generation of `flexible_rest_to_rest` (64 candidates x 32 training plants = 2048
rollouts, 1500 RK4 steps) through `flexarm.rollout`, as `Task.run` builds it (each member
saturated at the task's limit, in a `Population`): once as it is (the lanes serve a population
of saturated state feedbacks or MLPs), once on the scalar engine (`FLEXARM_LANES=off`).
The two alternate, best of `--repeats`; the script checks that the records are the same bits.

Usage: python benchmarks/population_lanes.py [--repeats R] [--threads T]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexarm as fa
from flexarm import bench
from flexarm.controllers import Population, Saturated


def population(task, fam, params) -> Population:
    """The generation as `Task.run` builds it."""
    members = [Saturated(fam.build(p), [task.u_max]) for p in params]
    return Population(members, task.n_train, design_model=task.nominal)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    task = bench.task("flexible_rest_to_rest").replace(n_train=32)
    plants = task.plants("train")
    models = list(plants.models) * 64
    x0 = np.tile(plants.x0, (64, 1))
    for name in ["strain_pd", "mlp"]:
        fam = bench.family(task, name)
        rng = np.random.default_rng(1)
        params = [fam.from_unit(v) for v in rng.uniform(0, 1, (64, len(fam.start)))]

        times: dict[str, list[float]] = {"lanes": [], "scalar": []}
        res = {}
        for _ in range(args.repeats):
            for key in times:
                ctrl = population(task, fam, params)
                os.environ["FLEXARM_LANES"] = "off" if key == "scalar" else "on"
                t0 = time.perf_counter()
                res[key] = fa.rollout(
                    models,
                    ctrl,
                    x0,
                    dt=task.dt,
                    steps=task.steps,
                    integrator=task.integrator,
                    control_every=task.control_every,
                    record_every=task.record_every,
                    threads=args.threads,
                )
                times[key].append(time.perf_counter() - t0)
        os.environ.pop("FLEXARM_LANES")
        same = np.array_equal(res["lanes"].x.view(np.uint64), res["scalar"].x.view(np.uint64))
        lanes, scalar = min(times["lanes"]), min(times["scalar"])
        print(
            f"{name}: lanes {lanes:.3f} s, scalar {scalar:.3f} s (best of {args.repeats}): "
            f"{scalar / lanes:.2f}x; records the same bits: {same}"
        )


if __name__ == "__main__":
    main()
