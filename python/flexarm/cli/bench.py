"""`flexarm bench`: the controller benchmark (`flexarm.bench`).

* `flexarm bench list`: the tasks (name, version, doc) and their controller families;
* `flexarm bench run TASK --controllers pd,mlp --budget 2000 --seeds 0 1 2 -o DIR` (add
  `--quick` for a check of the pipeline in seconds): tunes
  every family with the same budget (rollouts per seed) on the task's training set, evaluates
  the untuned start and the tuned controllers on the evaluation set, and writes
  `rollouts.parquet`, `summary.parquet`, `summary.md`, `tuning.json`, `metrics.png`,
  `trajectories.png` (see `flexarm.bench.compare`). `--scheduler tcp://host:8786` (or a
  scheduler file `.json`) or `--dask-local N` evaluates every generation on a Dask cluster in
  parts of `--chunk` members, with the same files bit for bit.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from typing import Any

from . import execution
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
    execution.add_arguments(r)
    r.add_argument(
        "--chunk",
        type=int,
        default=None,
        metavar="K",
        help="on Dask: candidates per task (default: a generation spread over the worker threads)",
    )
    r.add_argument(
        "--retries",
        type=int,
        default=2,
        help="on Dask: re-runs of a task that raised (a task whose worker died is always re-run)",
    )
    r.add_argument(
        "--connect-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="on Dask: an unreachable scheduler fails after S seconds",
    )
    r.add_argument("--no-plot", action="store_true", help="skip the PNGs")
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.set_defaults(run=run_bench)


def run_list(args: argparse.Namespace) -> int:
    from ..bench import FAMILIES, TASKS

    for make in TASKS.values():
        task = make()
        print(f"{task.label}  [{', '.join(FAMILIES.get(task.name, {}))}]")
        print(f"    {task.doc}\n")
    return 0


def run_bench(args: argparse.Namespace) -> int:
    from ..bench import TASKS, compare
    from ..bench.compare import format_summary
    from ..bench.tasks import task as named_task

    try:
        task = named_task(args.task)
    except ValueError:
        raise UsageError(
            f"task {args.task!r} is unknown: expected one of {sorted(TASKS)}"
        ) from None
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
    for key in ("chunk", "retries"):
        value = getattr(args, key)
        if value is not None and value < (1 if key == "chunk" else 0):
            raise UsageError(f"--{key} = {value} is invalid: expected an integer >= "
                             f"{1 if key == 'chunk' else 0}")  # fmt: skip
    with _cluster(args) as (client, threads):
        try:
            out = compare.compare(
                task, names, budget=budget, seeds=seeds, method=args.method, out=args.out,
                threads=threads, progress=not args.quiet, plots=not args.no_plot,
                client=client, chunk=args.chunk, retries=args.retries,
            )  # fmt: skip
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


@contextlib.contextmanager
def _cluster(args: argparse.Namespace) -> Iterator[tuple[Any, int | None]]:
    """`(client, engine threads per task)`: `(None, --threads)` locally; a Dask client (and
    the LocalCluster it started) for `--scheduler` / `--dask-local`, closed on exit. A missing
    `distributed` package or an unreachable scheduler is a `UsageError` before any rollout."""
    scheduler, local_workers = args.scheduler, args.dask_local
    if scheduler is None and local_workers is None:
        yield None, args.threads
        return
    where = "--scheduler" if scheduler is not None else "--dask-local"
    if local_workers is not None and local_workers < 1:
        raise UsageError(f"--dask-local = {local_workers}: expected an integer >= 1")
    if not args.connect_timeout > 0:
        raise UsageError(f"--connect-timeout = {args.connect_timeout}: expected seconds > 0")
    from flexarm import distributed as fd

    try:
        fd.require_distributed()
    except ImportError as exc:
        raise UsageError(f"{where}: {exc}") from exc
    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(fd.connect(
                scheduler, local_workers=local_workers, timeout=args.connect_timeout
            ))  # fmt: skip
        except (ConnectionError, RuntimeError, OSError) as exc:
            raise UsageError(f"{where}: {exc}") from exc
        threads = args.threads
        if threads is None and local_workers is not None:
            threads = fd.cpu_share(local_workers)
        yield client, threads
