"""Closed-loop rollouts per second during a CMA-ES run on the flexible-link task, native
controllers against the same evaluation with a Python-callback controller (not a test:
timings are never asserted).

Task `flexible_rest_to_rest` (flexarm.bench): the 2-mode flexible link, 3 s at RK4 2 ms with
a 10 ms control period, 32 training plants. CMA-ES (`cma`, population 64) proposes each
generation; the generation (64 candidates x 32 plants = 2048 rollouts) is evaluated

* natively: one `Task.run` call, a `Population` of native controllers (the tuner's path;
  the engine runs a population of saturated state feedbacks or of MLPs in its SIMD lanes);
* by callback: one `flexarm.rollout` with `Callback(fn)`, `fn(t, x (N, nx))` evaluating the
  same controllers in numpy, (a) vectorised over the whole batch (the fastest Python form:
  one numpy call per control period) and (b) row by row (a controller written for one arm,
  looped over the batch each period), then the same metrics and cost. The integration is
  native on every path, so (a) differs from the native path only by the controller and the
  lockstep synchronisation per control period.

Both see the same candidates (CMA-ES is told the native costs); the script checks that the
two costs agree and prints rollouts per wall second for each path and their ratio (target:
native >= 50x callback). Families: `strain_pd` (`JointPDStrainFeedback`, a native
`StateFeedback`; callback `u = -K_i (x - x_ref)` per rollout) and `mlp` (the 6-8-1 tanh
policy; callback a batched numpy forward pass).

`--cpu-time` times the process's CPU seconds instead of wall seconds: with `--threads 1`
both paths run on one core, so the ratio holds on a loaded machine (where the wall time
depends on the other jobs) and is the single-core ratio of an idle one.

`--profile` adds a split of one more native generation: the batch rollout call, the task's
metrics and the rest of `Task.run` (the population's set-up, the cost).

Usage: python benchmarks/tuning_throughput.py [--family strain_pd|mlp] [--generations G]
       [--population P] [--plants M] [--threads T] [--cpu-time] [--quick] [--profile]
"""

from __future__ import annotations

import argparse
import importlib
import time

import numpy as np

import flexarm as fa
from flexarm import bench
from flexarm.angles import wrap_angle


def per_rollout(fn):
    """The same law called row by row: a Python controller written for one arm at a time
    (`u_i = law(x_i)`), looped over the batch at each control period."""

    def looped(t: float, x: np.ndarray) -> np.ndarray:
        u = np.empty((x.shape[0], 1))
        for i in range(x.shape[0]):
            u[i] = fn(t, x[i : i + 1], rows=slice(i, i + 1))[0]
        return u

    return looped


def callback_for(task, fam, name: str, params: np.ndarray, per: int):
    """`fn(t, x (N, nx)) -> u (N, 1)` evaluating candidate `i // per` on row `i`, in numpy,
    saturated at the task's limit."""
    model, x_ref, u_max = task.nominal, task.x_ref, task.u_max
    if name == "strain_pd":
        gains = np.repeat(np.stack([fam.build(p).gain(model)[0] for p in params]), per, axis=0)
        wrap = np.arange(model.nx) < model.n_joints

        def fn(t: float, x: np.ndarray, rows: slice = slice(None)) -> np.ndarray:
            e = x - x_ref
            e[:, wrap] = wrap_angle(e[:, wrap])
            return np.clip(-np.einsum("ij,ij->i", gains[rows], e), -u_max, u_max)[:, None]

        return fn
    nets = [fam.build(p) for p in params]
    w1 = np.repeat(np.stack([n.weights[0] for n in nets]), per, axis=0)
    b1 = np.repeat(np.stack([n.biases[0] for n in nets]), per, axis=0)
    w2 = np.repeat(np.stack([n.weights[1] for n in nets]), per, axis=0)
    b2 = np.repeat(np.stack([n.biases[1] for n in nets]), per, axis=0)
    net = nets[0]
    wrap = np.asarray(net.wrap)

    def fn(t: float, x: np.ndarray, rows: slice = slice(None)) -> np.ndarray:
        e = x - net.input_mean
        e[:, wrap] = wrap_angle(e[:, wrap])
        h = np.tanh(np.einsum("nij,nj->ni", w1[rows], e / net.input_scale) + b1[rows])
        y = np.einsum("nij,nj->ni", w2[rows], h) + b2[rows]
        return np.clip(np.asarray(net.output_scale) * np.tanh(y), -u_max, u_max)

    return fn


def callback_costs(task, fn, n_candidates: int, threads: int | None) -> np.ndarray:
    plants = task.plants("train")
    models = list(plants.models) * n_candidates
    x0 = np.tile(plants.x0, (n_candidates, 1))
    res = fa.rollout(
        models,
        fa.controllers.Callback(fn),
        x0,
        dt=task.dt,
        steps=task.steps,
        integrator=task.integrator,
        control_every=task.control_every,
        record_every=task.record_every,
        threads=threads,
        outputs=list(task.outputs),
    )
    tiled = bench.PlantSet(tuple(models), x0, {})
    metrics = task.metrics(res, tiled)
    return task.cost(metrics, res.ok).reshape(n_candidates, -1).mean(axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", default="strain_pd", choices=["strain_pd", "mlp"])
    ap.add_argument("--generations", type=int, default=3)
    ap.add_argument("--population", type=int, default=64)
    ap.add_argument("--plants", type=int, default=32)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--cpu-time", action="store_true", help="process CPU s, not wall s")
    ap.add_argument("--quick", action="store_true", help="a tiny size, to check the script runs")
    ap.add_argument("--profile", action="store_true", help="split one native generation")
    args = ap.parse_args()
    if args.quick:
        args.generations, args.population, args.plants = 1, 4, 2
    import cma

    clock = time.process_time if args.cpu_time else time.perf_counter
    unit = "CPU s" if args.cpu_time else "s"

    task = bench.task("flexible_rest_to_rest").replace(n_train=args.plants)
    if args.quick:
        task = task.replace(steps=100)
    fam = bench.family(task, args.family)
    es = cma.CMAEvolutionStrategy(
        fam.to_unit(fam.start),
        0.25,
        {"bounds": [0, 1], "popsize": args.population, "seed": 1, "verbose": -9},
    )
    t_native = t_callback = t_looped = 0.0
    n = args.population * args.plants
    worst = 0.0
    task.plants("train")  # build the plants outside the timings
    for g in range(args.generations):
        z = np.asarray(es.ask())
        params = np.stack([fam.from_unit(v) for v in z])
        t0 = clock()
        ev = task.run([fam.build(p) for p in params], "train", threads=args.threads)
        native = ev.cost.reshape(args.population, -1).mean(axis=1)
        t_native += clock() - t0
        t0 = clock()
        fn = callback_for(task, fam, args.family, params, args.plants)
        slow = callback_costs(task, fn, args.population, args.threads)
        t_callback += clock() - t0
        t0 = clock()
        looped = callback_costs(task, per_rollout(fn), args.population, args.threads)
        t_looped += clock() - t0
        worst = max(
            worst, float(np.max(np.abs(slow - native))), float(np.max(np.abs(looped - native)))
        )
        es.tell(list(z), native.tolist())
        print(f"generation {g}: best cost {native.min():.4g}")
    total = n * args.generations
    print(
        f"family {args.family}, population {args.population} x {args.plants} plants, "
        f"{args.generations} generations, {task.steps} steps per rollout"
    )
    print(f"native:   {total / t_native:10.1f} rollouts/{unit} ({t_native:.2f} {unit})")
    print(f"callback: {total / t_callback:10.1f} rollouts/{unit} ({t_callback:.2f} {unit})")
    print(f"callback, row by row: {total / t_looped:10.1f} rollouts/{unit} ({t_looped:.2f} {unit})")
    print(f"ratio native / vectorised callback: {t_callback / t_native:.1f}x")
    print(f"ratio native / row-by-row callback: {t_looped / t_native:.1f}x (target >= 50x)")
    print(f"max |cost native - cost callback| over candidates: {worst:.3g}")
    if args.profile:
        profile_generation(task, fam, np.asarray(es.ask()), args.threads)


def profile_generation(task, fam, z: np.ndarray, threads: int | None) -> None:
    """Prints the wall time of one native generation's parts: building the controllers, the
    batch rollout (`flexarm.rollout`, timed inside `Task.run`), the task's metrics, and the
    rest of `Task.run` (the population's set-up and the cost)."""
    # The module (`flexarm.bench.task` the attribute is the task look-up function).
    task_module = importlib.import_module("flexarm.bench.task")

    spent = {"rollout": 0.0, "metrics": 0.0}
    inner, metrics = task_module.rollout, task.metrics

    def timed(*a, **k):
        t0 = time.perf_counter()
        out = inner(*a, **k)
        spent["rollout"] += time.perf_counter() - t0
        return out

    def timed_metrics(res, plants):
        t0 = time.perf_counter()
        out = metrics(res, plants)
        spent["metrics"] += time.perf_counter() - t0
        return out

    t0 = time.perf_counter()
    members = [fam.build(fam.from_unit(v)) for v in z]
    t_build = time.perf_counter() - t0
    timed_task = task.replace(metrics=timed_metrics)
    timed_task.plants("train")  # the plant set is built once per task, outside the timing
    task_module.rollout = timed
    try:
        t0 = time.perf_counter()
        timed_task.run(members, "train", threads=threads)
        t_run = time.perf_counter() - t0
    finally:
        task_module.rollout = inner
    rest = t_run - spent["rollout"] - spent["metrics"]
    print(
        f"profile of one generation: building {len(members)} controllers {t_build:.3f} s, "
        f"Task.run {t_run:.3f} s = batch rollout {spent['rollout']:.3f} s "
        f"({100 * spent['rollout'] / t_run:.0f} %) + metrics {spent['metrics']:.3f} s "
        f"+ rest {rest:.3f} s"
    )


if __name__ == "__main__":
    main()
