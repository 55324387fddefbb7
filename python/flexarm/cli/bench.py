"""`flexarm bench`: the controller benchmark (`flexarm.bench`).

* `flexarm bench list`: the tasks (name, version, doc) and their controller families;
* `flexarm bench run TASK --controllers pd,mlp --budget 2000 --seeds 0 1 2 -o DIR` (add
  `--quick` for a check of the pipeline in seconds): tunes
  every family with the same budget (rollouts per seed) on the task's training set, evaluates
  the untuned start and the tuned controllers on the evaluation set, and writes
  `rollouts.parquet`, `summary.parquet`, `summary.md`, `tuning.json`, `metrics.png`,
  `trajectories.png` (see `flexarm.bench.compare`).
"""

from __future__ import annotations

import argparse

from .errors import UsageError

# `--quick`: the same command at a size that runs in seconds (README commands are tested so).
QUICK = {"budget": 16, "n_train": 4, "n_eval": 8}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="tune and compare controllers on a benchmark task")
    bsub = p.add_subparsers(dest="bench_command", required=True, metavar="ACTION")
    lst = bsub.add_parser("list", help="list the tasks and their controller families")
    lst.set_defaults(run=run_list)
    r = bsub.add_parser("run", help="tune every family, evaluate, write tables and plots")
    r.add_argument("task", help="task name (see `flexarm bench list`)")
    r.add_argument(
        "--controllers",
        required=True,
        help="comma-separated family names, e.g. pd,strain_pd,mlp,fuzzy",
    )
    r.add_argument("--budget", type=int, default=2048, help="tuning rollouts per family and seed")
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="tuning seeds")
    r.add_argument("--method", default="cma", choices=["cma", "de", "random"])
    r.add_argument("--n-train", type=int, default=None, help="training plants (task default)")
    r.add_argument("--n-eval", type=int, default=None, help="evaluation plants (task default)")
    r.add_argument("-o", "--out", default="flexarm-bench", help="output folder (created)")
    r.add_argument("--threads", type=int, default=None, help="worker threads (default: all)")
    r.add_argument("--quick", action="store_true", help="a check of the whole pipeline at a "
                   f"small size: budget {QUICK['budget']}, the first seed, {QUICK['n_train']} "
                   f"training and {QUICK['n_eval']} evaluation plants (results not "
                   "meaningful)")  # fmt: skip
    r.add_argument("--no-plot", action="store_true", help="skip the PNGs")
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.set_defaults(run=run_bench)


def run_list(args: argparse.Namespace) -> int:
    from ..bench import FAMILIES, TASKS

    for name, make in TASKS.items():
        task = make()
        print(f"{task.label}  [{', '.join(FAMILIES.get(name, {}))}]")
        print(f"    {task.doc}\n")
    return 0


def run_bench(args: argparse.Namespace) -> int:
    from ..bench import TASKS, compare
    from ..bench.compare import format_summary

    if args.task not in TASKS:
        raise UsageError(f"task {args.task!r} is unknown: expected one of {sorted(TASKS)}")
    task = TASKS[args.task]()
    changes = {}
    for key, value in (("n_train", args.n_train), ("n_eval", args.n_eval)):
        if value is not None:
            if value < 1:
                raise UsageError(f"--{key.replace('_', '-')} = {value} is invalid: expected >= 1")
            changes[key] = value
    budget, seeds = args.budget, args.seeds
    if args.quick:
        changes.update(n_train=QUICK["n_train"], n_eval=QUICK["n_eval"])
        budget, seeds = QUICK["budget"], seeds[:1]
        print(
            f"--quick: budget {budget}, seed {seeds[0]}, {QUICK['n_train']} training and "
            f"{QUICK['n_eval']} evaluation plants (a check of the pipeline, not results)"
        )
    task = task.replace(**changes)
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    try:
        out = compare.compare(
            task,
            names,
            budget=budget,
            seeds=seeds,
            method=args.method,
            out=args.out,
            threads=args.threads,
            progress=not args.quiet,
            plots=not args.no_plot,
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    metric_names = [
        k[len("median_") :]
        for k in out["summary"][0]
        if k.startswith("median_") and k != "median_cost"
    ]
    print(format_summary(out["summary"], metric_names))
    print(
        f"wrote {args.out}/rollouts.parquet, summary.md, tuning.json"
        + ("" if args.no_plot else ", metrics.png, trajectories.png")
    )
    return 0
