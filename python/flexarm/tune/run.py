"""`tune(family, task, budget, method=...)`: population-based tuning on a task's training set.

Each generation of `population` candidates is one batch rollout call (`Task.run` with a
`Population` controller: every candidate on every training plant). A candidate's objective is
the mean over the training plants of the task's per-rollout cost (a weighted sum of metrics;
failed rollouts cost `failure_penalty`). The optimisers work in the unit box of the family's
bounds:

* `"cma"`: CMA-ES (the `cma` package, `pip install flexarm[tune]`), started at the family's
  `start` with step size `sigma0` (in the unit box), box-constrained; the start is the first
  candidate of the first generation;
* `"de"`: scipy's differential evolution (`vectorized=True`, deferred updating, no polish),
  the initial population uniform in the box with the start as its first member;
* `"random"`: uniform random search (the start is the first candidate), the baseline.

The budget is a number of rollouts: `generations = budget // (population * n_train)`. The
seed fixes the whole run (the optimiser's random numbers; the plants are the task's seeded
training set): the same seed gives the same result bit for bit, for any thread count.

`checkpoint=path` (`.npz`) stores every evaluated generation; a run with the same arguments
and checkpoint replays the optimiser, takes the stored costs instead of re-running them (after
checking that the candidates are bit-identical) and continues: a stopped run resumes where it
stopped, with the same final result as an uninterrupted one.

`client=` (a `distributed.Client`) evaluates each generation on a Dask cluster in parts of
`chunk` consecutive members (`flexarm.tune.cluster`), with the same costs bit for bit and so
the same run; a part whose worker died is run again by the scheduler, one that raised up to
`retries` times. A checkpoint written locally resumes on the cluster and back.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, ParameterTypeError
from .family import Family

METHODS = ("cma", "de", "random")
_MIN_POPULATION = {"cma": 2, "de": 5, "random": 1}


@dataclasses.dataclass(frozen=True)
class TuneResult:
    """`best (d,)` the best parameters evaluated, `best_cost` their training objective;
    `history`: per generation `(best so far, generation median)`; `n_rollouts`: rollouts
    the run consumed (`generations * population * n_train`)."""

    family: str
    task: str
    method: str
    seed: int
    budget: int
    population: int
    generations: int
    n_rollouts: int
    best: np.ndarray
    best_cost: float
    history: np.ndarray
    candidates: np.ndarray
    costs: np.ndarray


def _int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterTypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ParameterError(f"{name} = {value} is invalid: expected an integer >= {minimum}")
    return int(value)


class _Evaluator:
    """Evaluates generations (one batch each), replaying a checkpoint where it has them."""

    def __init__(
        self,
        family: Family,
        task: Any,
        header: dict[str, Any],
        threads: int | None,
        checkpoint: Path | None,
        bar: Any,
        cluster: dict[str, Any] | None = None,
    ) -> None:
        self.family, self.task, self.header = family, task, header
        self.threads, self.checkpoint, self.bar = threads, checkpoint, bar
        self.cluster = cluster
        self.unit_start = family.to_unit(family.start)
        self.params: list[np.ndarray] = []
        self.costs: list[np.ndarray] = []
        self.stored: list[tuple[np.ndarray, np.ndarray]] = []
        if checkpoint is not None and checkpoint.exists():
            with np.load(checkpoint, allow_pickle=False) as data:
                stored_header = json.loads(str(data["header"]))
                if stored_header != header:
                    raise ParameterError(
                        f"checkpoint {checkpoint} is of another run: {stored_header} "
                        f"(expected {header})"
                    )
                n = int(data["n"])
                self.stored = [(data[f"p{g}"], data[f"c{g}"]) for g in range(n)]

    def __call__(self, unit: np.ndarray) -> np.ndarray:
        # The start maps back to itself exactly (the optimisers' scalings may move it by ulps).
        params = np.stack(
            [
                self.family.start
                if np.max(np.abs(z - self.unit_start)) <= 1e-12
                else self.family.from_unit(z)
                for z in unit
            ]
        )
        g = len(self.params)
        if g < len(self.stored):
            stored_p, stored_c = self.stored[g]
            if not np.array_equal(stored_p, params):
                raise ParameterError(
                    f"checkpoint {self.checkpoint}: generation {g} differs from this run's "
                    "candidates (another seed or version?)"
                )
            costs = stored_c
            self.bar.update(params.shape[0] * self.task.n_train)
        elif self.cluster is not None:
            from .cluster import generation_costs

            members = [self.family.build(p) for p in params]
            costs = generation_costs(
                **self.cluster, task=self.task, members=members, threads=self.threads,
                done=lambda k: self.bar.update(k * self.task.n_train),
            )  # fmt: skip
        else:
            members = [self.family.build(p) for p in params]
            ev = self.task.run(members, "train", threads=self.threads)
            costs = ev.cost.reshape(len(members), -1).mean(axis=1)
            self.bar.update(params.shape[0] * self.task.n_train)
        self.params.append(params)
        self.costs.append(costs)
        if g >= len(self.stored) and self.checkpoint is not None:
            self._save()
        return costs

    def _save(self) -> None:
        arrays: dict[str, Any] = {
            "header": np.array(json.dumps(self.header)),
            "n": np.array(len(self.params)),
        }
        for g, (p, c) in enumerate(zip(self.params, self.costs, strict=True)):
            arrays[f"p{g}"], arrays[f"c{g}"] = p, c
        tmp = self.checkpoint.with_name(self.checkpoint.name + ".tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, self.checkpoint)


def tune(
    family: Family,
    task: Any,
    budget: int,
    *,
    method: str = "cma",
    seed: int = 0,
    population: int | None = None,
    sigma0: float = 0.25,
    threads: int | None = None,
    progress: bool = True,
    checkpoint: str | Path | None = None,
    client: Any = None,
    chunk: int | None = None,
    retries: int = 2,
) -> TuneResult:
    """Tunes `family` on `task`'s training set within `budget` rollouts (see the module
    docstring). `population`: candidates per generation (default 8, 10 for `"de"`, reduced to
    fit the budget). `client`: a `distributed.Client` to evaluate the generations on, in
    parts of `chunk` members (default: the generation spread over the cluster's threads);
    `threads` is then the engine's threads per part on the worker. `ParameterError` for a
    budget below one generation of the method's smallest population, an unknown method or
    bad sizes."""
    if not isinstance(family, Family):
        raise ParameterTypeError(
            f"family must be a flexarm.tune.Family, got {type(family).__name__}"
        )
    if method not in METHODS:
        raise ParameterError(f"method = {method!r} is invalid: expected one of {METHODS}")
    budget = _int(budget, "budget", 1)
    seed = _int(seed, "seed", 0)
    n_train = task.n_train
    smallest = _MIN_POPULATION[method]
    if population is None:
        population = max(smallest, min(10 if method == "de" else 8, budget // n_train))
    population = _int(population, "population", smallest)
    if budget < population * n_train:
        raise ParameterError(
            f"budget = {budget} is invalid: expected at least one generation of {population} "
            f"candidates x {n_train} training plants = {population * n_train} rollouts"
        )
    if not (math.isfinite(sigma0) and sigma0 > 0):
        raise ParameterError(f"sigma0 = {sigma0} is invalid: expected a finite number > 0")
    generations = budget // (population * n_train)
    cluster = None
    if client is not None:
        if chunk is not None:
            chunk = _int(chunk, "chunk", 1)
        cluster = {"client": client, "chunk": chunk, "retries": _int(retries, "retries", 0)}
    header = {
        "family": family.name,
        "task": task.label,
        "method": method,
        "seed": seed,
        "budget": budget,
        "population": population,
        "dim": family.dim,
        "sigma0": sigma0,
        "n_train": n_train,
        "task_seed": task.seed,
    }
    from tqdm.auto import tqdm

    path = None if checkpoint is None else Path(checkpoint)
    with tqdm(
        total=generations * population * n_train,
        unit="rollout",
        desc=f"{family.name}/{method}",
        disable=not progress,
        leave=False,
    ) as bar:
        ev = _Evaluator(family, task, header, threads, path, bar, cluster)
        _OPTIMISERS[method](ev, family, generations, population, seed, sigma0)
    params = np.concatenate(ev.params)
    costs = np.concatenate(ev.costs)
    best_i = int(np.argmin(costs))
    best_so_far = np.minimum.accumulate([c.min() for c in ev.costs])
    history = np.column_stack([best_so_far, [np.median(c) for c in ev.costs]])
    return TuneResult(
        family.name,
        task.label,
        method,
        seed,
        budget,
        population,
        len(ev.costs),
        int(costs.size * n_train),
        params[best_i].copy(),
        float(costs[best_i]),
        history,
        params,
        costs,
    )


def _cma(
    ev: _Evaluator, family: Family, generations: int, population: int, seed: int, sigma0: float
) -> None:
    try:
        import cma
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("method='cma' needs the cma package: pip install flexarm[tune]") from exc
    # cma treats seed 0 as "from the clock": derive a positive one from the run's seed.
    cma_seed = int(np.random.SeedSequence(seed).generate_state(1)[0] % (2**31 - 1)) + 1
    opts = {
        "bounds": [0.0, 1.0],
        "popsize": population,
        "seed": cma_seed,
        "verbose": -9,
        "tolx": 0.0,
        "tolfun": 0.0,
        "tolfunhist": 0.0,
        "tolstagnation": 10**9,
    }
    es = cma.CMAEvolutionStrategy(family.to_unit(family.start), sigma0, opts)
    for g in range(generations):
        z = np.asarray(es.ask(), dtype=np.float64)
        if g == 0:
            # The start itself is the first candidate (as for the other methods, so the best is
            # never worse than the start on the training set). Not `es.inject`: its bound
            # handling moves a start that lies on a bound.
            z[0] = family.to_unit(family.start)
        es.tell(list(z), ev(z).tolist())


def _de(
    ev: _Evaluator, family: Family, generations: int, population: int, seed: int, sigma0: float
) -> None:
    from scipy.optimize import differential_evolution

    rng = np.random.default_rng(seed)
    init = rng.uniform(size=(population, family.dim))
    init[0] = family.to_unit(family.start)
    if generations == 0:  # pragma: no cover - excluded by the budget check
        return
    differential_evolution(
        lambda x: ev(np.ascontiguousarray(np.atleast_2d(x.T))),
        [(0.0, 1.0)] * family.dim,
        init=init,
        maxiter=generations - 1,
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=0.0,
        atol=0.0,
        rng=rng,
    )


def _random(
    ev: _Evaluator, family: Family, generations: int, population: int, seed: int, sigma0: float
) -> None:
    rng = np.random.default_rng(seed)
    for g in range(generations):
        z = rng.uniform(size=(population, family.dim))
        if g == 0:
            z[0] = family.to_unit(family.start)
        ev(z)


_OPTIMISERS = {"cma": _cma, "de": _de, "random": _random}

__all__ = ["METHODS", "TuneResult", "tune"]
