"""Throughput of a large sweep on Dask against one process (not a test: timings are never
asserted), and the per-task overhead, to choose `[execution] chunk`.

The sweep: a two-link flexible chain (3 clamped-mass modes per link, 6 modes, gravity, 1 %
modal damping) under a joint PD law, one model per rollout (payload mass drawn uniformly in
[0.05, 0.2] kg, as a Monte Carlo study), `N` rollouts of `T` seconds at `dt = 0.5 ms` (RK4),
final states only (`record_every = 0`, so transfer sizes stay small).

* local: `fa.rollout` of the whole batch on every core of this machine;
* dask-k: `flexarm.distributed.map_rollouts` on a `LocalCluster` of k single-threaded worker
  processes (k = 1, 2), each task running the engine on `cores / k` threads, chunk `C`; the
  first batch (workers importing flexarm) is a warm-up and not timed. Every Dask result is
  checked equal to the local one bit for bit.
* overhead: `M` tasks of one rollout of one step each on the 2-worker cluster; wall time / M
  is the cost of a task (submission, pickling, scheduling, transfer back). A chunk should take
  well over that: chunk >= overhead * 100 / (time per rollout) keeps it under 1 %.

Prints rollouts/s, steps/s and the speed-up over local. On one machine Dask cannot beat
the engine's own threads (it adds processes and transfers); the numbers show what a chunk
costs so that a cluster of many machines can be sized. The 2 cores are shared: expect +-30 %.

Usage: python benchmarks/dask_scaling.py [--n N] [--seconds T] [--chunk C] [--tasks M]
       [--repeat R] [--tiny]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexarm as fa
from flexarm import distributed as fd

DT = 5e-4


def chain(tip_mass: float) -> fa.PlanarChain:
    return fa.PlanarChain(
        [fa.Link.flexible(1.0, 1.0, 10.0, modes=3, damping_ratio=0.01, joint_inertia=0.1),
         fa.Link.flexible(0.8, 0.8, 6.0, modes=3, damping_ratio=0.01, tip_mass=tip_mass)],
        gravity=(0.0, -9.81),
    )  # fmt: skip


def pd(model: fa.Model) -> fa.controllers.StateFeedback:
    """Joint PD towards 0.5 rad on both joints: `u = -K (x - x_ref)`."""
    gain = np.zeros((model.nu, model.nx))
    for i in range(model.nu):
        gain[i, i], gain[i, model.nq + i] = 20.0, 5.0
    x_ref = np.zeros(model.nx)
    x_ref[: model.n_joints] = 0.5
    return fa.controllers.StateFeedback(gain, x_ref=x_ref)


def study(n: int) -> tuple[list[fa.Model], fa.controllers.Controller, np.ndarray]:
    rng = np.random.default_rng(2024)
    models = [chain(float(m)) for m in rng.uniform(0.05, 0.2, n)]
    x0 = np.zeros((n, models[0].nx))
    x0[:, :2] = rng.uniform(-0.3, 0.3, (n, 2))
    return models, pd(models[0]), x0


def best_of(repeat: int, run) -> tuple[float, fa.RolloutResult]:
    best, res = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        res = run()
        best = min(best, time.perf_counter() - start)
    assert res is not None
    return best, res


def overhead(client, model, ctrl, x0: np.ndarray, repeat: int, per_rollout: float) -> None:
    """Prints the wall time per task of one-rollout, one-step tasks; `per_rollout` (s) is one
    rollout of the sweep on one core."""
    tiny = {"dt": DT, "steps": 1, "record_every": 0, "threads": 1}
    fd.map_rollouts(client, model, ctrl, x0, chunk=1, **tiny)
    wall, _ = best_of(repeat, lambda: fd.map_rollouts(client, model, ctrl, x0, chunk=1, **tiny))
    per_task = wall / len(x0)
    print(
        f"\nper-task overhead: {per_task * 1e3:.2f} ms ({len(x0)} one-step tasks on 2 "
        f"workers); one rollout takes {per_rollout * 1e3:.2f} ms on one core, so chunk >= "
        f"{max(1, round(100 * per_task / per_rollout))} keeps the overhead under 1 %"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="rollouts")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time per rollout (s)")
    ap.add_argument("--chunk", type=int, default=256, help="rollouts per Dask task")
    ap.add_argument("--tasks", type=int, default=200, help="tasks for the overhead measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tiny", action="store_true", help="a seconds-long check that it runs")
    args = ap.parse_args()
    if args.tiny:
        args.n, args.seconds, args.chunk, args.tasks, args.repeat = 16, 0.01, 4, 10, 1
    steps = round(args.seconds / DT)
    kw = {"dt": DT, "steps": steps, "record_every": 0}
    models, ctrl, x0 = study(args.n)
    cores = os.cpu_count() or 1
    print(
        f"N = {args.n} rollouts of {args.seconds:g} s ({steps} RK4 steps, nx = "
        f"{models[0].nx}), chunk = {args.chunk}, cores = {cores}, best of {args.repeat}\n"
    )
    print(f"{'backend':>10} {'wall (s)':>10} {'rollouts/s':>12} {'Msteps/s':>10} {'vs local':>9}")

    def row(name: str, wall: float, local: float) -> None:
        rate = args.n / wall
        print(f"{name:>10} {wall:10.3f} {rate:12.1f} {rate * steps / 1e6:10.3f} "
              f"{local / wall:9.2f}")  # fmt: skip

    local_wall, local = best_of(args.repeat, lambda: fa.rollout(models, ctrl, x0, **kw))
    row("local", local_wall, local_wall)

    for workers in (1, 2):
        with fd.connect(local_workers=workers) as client:
            client.wait_for_workers(workers)
            threads = fd.cpu_share(workers)

            def run(client=client, threads=threads) -> fa.RolloutResult:
                return fd.map_rollouts(client, models, ctrl, x0, chunk=args.chunk,
                                       threads=threads, **kw)  # fmt: skip

            run()  # warm-up: the workers import flexarm
            wall, res = best_of(args.repeat, run)
            if res.x_final.tobytes() != local.x_final.tobytes():
                raise RuntimeError(f"dask-{workers} differs from the local run")
            row(f"dask-{workers}", wall, local_wall)

            if workers == 2:
                overhead(client, models[0], ctrl, x0[: args.tasks], args.repeat,
                         local_wall * cores / args.n)  # fmt: skip


if __name__ == "__main__":
    main()
