"""Simulation-based tuning of controller parameters on a benchmark task.

A `Family` is a parameter vector with bounds and a builder (gains of a classical law, MLP
weights, fuzzy centres and consequents); `tune(family, task, budget, method=...)` runs CMA-ES
(`cma`), differential evolution (scipy) or random search, each generation one batch rollout on
the task's training set. See `flexarm.tune.run` for the objective, seeding and resuming, and
`flexarm.bench` for the tasks and the standard families.
"""

from __future__ import annotations

from .family import Family
from .run import METHODS, TuneResult, tune

__all__ = ["METHODS", "Family", "TuneResult", "tune"]
