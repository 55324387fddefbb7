"""Controller benchmark tasks and comparisons (issue 15).

* `Task` (`flexarm.bench.task`): a named, versioned task with a seeded training set and a
  disjoint evaluation set of plants and initial states; `TASKS` / `task(name)` the tasks.
* `FAMILIES` / `family(task, name)` (`flexarm.bench.families`): the controller families
  compared on each task, as `flexarm.tune.Family` objects.
* `compare(...)` (`flexarm.bench.compare`): tune every family with the same budget on the
  training set over several seeds, evaluate on the evaluation set, and write the Parquet
  tables, the summary and the plots (also `flexarm bench run TASK --controllers ...`).
"""

from __future__ import annotations

from . import compare
from .families import FAMILIES, family
from .task import SPLITS, Evaluation, PlantSet, Task
from .tasks import TASKS, task, tip_reference

__all__ = [
    "FAMILIES",
    "compare",
    "SPLITS",
    "TASKS",
    "Evaluation",
    "PlantSet",
    "Task",
    "family",
    "task",
    "tip_reference",
]
