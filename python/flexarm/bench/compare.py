"""The comparison report: tune every family with the same budget on a task's training set,
over several tuning seeds, evaluate the untuned start and each tuned controller on the
evaluation set, and write the tables and plots.

Files written to `out`:

* `rollouts.parquet`: one row per evaluation rollout: `task`, `task_version`, `controller`,
  `stage` (`untuned` / `tuned`), `method`, `tuning_budget` (rollouts), `seed` (tuning seed;
  -1 for the untuned start), `rollout` (index in the evaluation set), the sampled plant
  parameters, every metric, `cost`, `success`, `status`;
* `summary.parquet` and `summary.md`: per controller and stage, per metric the median and the
  5-95 % band over all evaluation rollouts (and seeds), the success rate, and the spread of
  the per-seed median cost (the tuning's own variability);
* `tuning.json`: the tuned parameters, training objective and history of each run;
* `metrics.png`: the metric distributions of the tuned controllers side by side;
* `trajectories.png`: each tuned controller (seed of the median cost) on the same evaluation
  plant (the first one).

With `client=` (a `distributed.Client`) every tuning generation is evaluated on the Dask
cluster in parts (`flexarm.tune.cluster`) and every evaluation run is one task there; the
tables equal the local run's bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..tune import TuneResult, tune
from .families import family
from .task import Evaluation, Task


def _rows(
    task: Task, name: str, stage: str, method: str, budget: int, seed: int, ev: Evaluation
) -> dict[str, list[Any]]:
    plants = task.plants("eval")
    n = len(plants)
    cols: dict[str, list[Any]] = {
        "task": [task.name] * n,
        "task_version": [task.version] * n,
        "controller": [name] * n,
        "stage": [stage] * n,
        "method": [method] * n,
        "tuning_budget": [budget] * n,
        "seed": [seed] * n,
        "rollout": list(range(n)),
    }
    for k, v in plants.params.items():
        cols[f"plant_{k}"] = [float(a) for a in v]
    for k, v in ev.metrics.items():
        cols[k] = [float(a) for a in np.asarray(v, dtype=np.float64)]
    cols["cost"] = [float(a) for a in ev.cost]
    cols["success"] = [bool(a) for a in ev.success]
    cols["status"] = [str(s) for s in ev.result.status]
    return cols


def _concat(tables: list[dict[str, list[Any]]]) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {k: [] for k in tables[0]}
    for t in tables:
        for k in out:
            out[k].extend(t[k])
    return out


def summarize(table: dict[str, list[Any]], metric_names: Sequence[str]) -> list[dict[str, Any]]:
    """One row per `(controller, stage)`: `median_*`, `p5_*`, `p95_*` per metric (finite
    values over the rollouts of all seeds), `success_rate`, and `seed_cost_min/max` (the
    range over seeds of the per-seed median cost)."""
    ctrl = np.asarray(table["controller"])
    stage = np.asarray(table["stage"])
    seed = np.asarray(table["seed"])
    rows = []
    for c in dict.fromkeys(table["controller"]):
        for s in ("untuned", "tuned"):
            sel = (ctrl == c) & (stage == s)
            if not sel.any():
                continue
            row: dict[str, Any] = {"controller": c, "stage": s, "n": int(sel.sum())}
            for m in [*metric_names, "cost"]:
                v = np.asarray(table[m], dtype=np.float64)[sel]
                v = v[np.isfinite(v)]
                p5, p50, p95 = np.percentile(v, [5, 50, 95]) if v.size else (np.nan,) * 3
                row.update({f"median_{m}": p50, f"p5_{m}": p5, f"p95_{m}": p95})
            row["success_rate"] = float(np.mean(np.asarray(table["success"])[sel]))
            per_seed = [
                np.median(np.asarray(table["cost"])[sel & (seed == k)])
                for k in np.unique(seed[sel])
            ]
            row["seed_cost_min"], row["seed_cost_max"] = min(per_seed), max(per_seed)
            rows.append(row)
    return rows


def format_summary(rows: list[dict[str, Any]], metric_names: Sequence[str]) -> str:
    """The summary as a Markdown table: median [p5, p95] per metric, success rate."""
    head = ["controller", "stage", *metric_names, "cost", "success", "cost over seeds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["controller"], r["stage"]]
        for m in [*metric_names, "cost"]:
            cells.append(f"{r[f'median_{m}']:.3g} [{r[f'p5_{m}']:.3g}, {r[f'p95_{m}']:.3g}]")
        cells.append(f"{r['success_rate']:.0%}")
        cells.append(f"{r['seed_cost_min']:.3g} - {r['seed_cost_max']:.3g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare(
    task: Task,
    controllers: Sequence[str],
    *,
    budget: int,
    seeds: Sequence[int] = (0, 1, 2),
    method: str = "cma",
    out: str | Path | None = None,
    threads: int | None = None,
    progress: bool = True,
    plots: bool = True,
    client: Any = None,
    chunk: int | None = None,
    retries: int = 2,
) -> dict[str, Any]:
    """Runs the comparison (see the module docstring); returns `{"table", "summary",
    "results"}` (`results[(controller, seed)]` the `TuneResult`s) and writes the files to
    `out` when given. Every family gets the same `budget` (rollouts) per seed. `client`,
    `chunk` (members per task), `retries`: run on a Dask cluster (`threads` per task)."""
    if not controllers:
        raise ParameterError("controllers is empty: expected at least one family name")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ParameterError("seeds is empty: expected at least one tuning seed")
    families = {name: family(task, name) for name in controllers}

    def evaluate(ctrl: Any) -> Evaluation:
        if client is None:
            return task.run(ctrl, "eval", threads=threads)
        from ..tune.cluster import evaluate as on_cluster

        return on_cluster(client, task, ctrl, "eval", threads)

    tables, results, evals = [], {}, {}
    for name, fam in families.items():
        ev = evaluate(fam.build(fam.start))
        tables.append(_rows(task, name, "untuned", "none", 0, -1, ev))
        for seed in seeds:
            res: TuneResult = tune(
                fam, task, budget, method=method, seed=seed, threads=threads, progress=progress,
                client=client, chunk=chunk, retries=retries,
            )  # fmt: skip
            results[(name, seed)] = res
            ev = evaluate(fam.build(res.best))
            evals[(name, seed)] = ev
            tables.append(_rows(task, name, "tuned", method, budget, seed, ev))
    table = _concat(tables)
    first = next(iter(evals.values())).metrics
    metric_names = [k for k, v in first.items() if np.asarray(v).dtype != bool]
    summary = summarize(table, metric_names)
    if out is not None:
        _write(Path(out), task, table, summary, metric_names, results, evals, families, plots)
    return {"table": table, "summary": summary, "results": results}


def _write(
    out: Path,
    task: Task,
    table: dict[str, list[Any]],
    summary: list[dict[str, Any]],
    metric_names: list[str],
    results: dict[tuple[str, int], TuneResult],
    evals: dict[tuple[str, int], Evaluation],
    families: dict[str, Any],
    plots: bool,
) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    out.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(table), out / "rollouts.parquet")
    pq.write_table(pa.Table.from_pylist(summary), out / "summary.parquet")
    text = f"# {task.label}\n\n{task.doc}\n\n" + format_summary(summary, metric_names) + "\n"
    (out / "summary.md").write_text(text)
    tuning = {
        f"{name}/seed{seed}": {
            "method": r.method,
            "budget": r.budget,
            "population": r.population,
            "generations": r.generations,
            "n_rollouts": r.n_rollouts,
            "train_cost": r.best_cost,
            "best": families[name].describe(r.best),
            "history_best": r.history[:, 0].tolist(),
        }
        for (name, seed), r in results.items()
    }
    (out / "tuning.json").write_text(json.dumps(tuning, indent=1))
    if plots:
        from .plots import plot_metrics, plot_trajectories

        plot_metrics(table, metric_names, out / "metrics.png", task.label)
        plot_trajectories(task, evals, out / "trajectories.png")


__all__ = ["compare", "format_summary", "summarize"]
