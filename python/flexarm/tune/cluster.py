"""A tuning generation evaluated on a Dask cluster, in parts of consecutive members.

Part `[a, b)` of a generation is one task: the worker runs members `a .. b - 1` on the task's
training set (`Task.run(..., first_member=a)`, so their sensor noise is the one they get in
the whole generation) and sends back their training objectives. A member's objective depends
only on its parameters, its plants and its rollout indices, so the gathered costs equal the
local run's bit for bit, whichever worker ran which part (on workers of the same build).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..controllers import Controller


def train_costs(
    task: Any, members: Sequence[Controller], first_member: int, threads: int | None
) -> np.ndarray:
    """`(len(members),)` mean training cost of each member (the local objective)."""
    ev = task.run(list(members), "train", threads=threads, first_member=first_member)
    return ev.cost.reshape(len(members), -1).mean(axis=1)


def default_chunk(client: Any, population: int) -> int:
    """Members per task: the generation spread over the cluster's worker threads."""
    from ..distributed import total_threads

    return max(1, math.ceil(population / total_threads(client)))


def generation_costs(
    client: Any,
    task: Any,
    members: Sequence[Controller],
    *,
    chunk: int | None,
    threads: int | None,
    retries: int,
    done: Callable[[int], Any] | None = None,
) -> np.ndarray:
    """`train_costs(task, members, 0, threads)` computed in parts of `chunk` members on
    `client`'s workers; `done(k)` is called here as each part of `k` members comes back."""
    from ..distributed import map_chunks, split

    size = default_chunk(client, len(members)) if chunk is None else chunk
    bounds = split(len(members), size)
    tasks = ((lo, (task, list(members[lo:hi]), lo, threads)) for lo, hi in bounds)
    costs = np.empty(len(members))
    for lo, part in map_chunks(client, train_costs, tasks, retries=retries,
                               name="flexarm-tune-part"):  # fmt: skip
        costs[lo : lo + part.shape[0]] = part  # type: ignore[misc]
        if done is not None:
            done(part.shape[0])
    return costs


def evaluate(
    client: Any, task: Any, controller: Controller, split: str, threads: int | None
) -> Any:
    """`task.run(controller, split, threads=threads)` as one task on `client`'s cluster."""
    from ..distributed import map_chunks

    ((_, ev),) = list(map_chunks(client, _run, [(0, (task, controller, split, threads))],
                                 name="flexarm-bench-eval"))  # fmt: skip
    return ev


def _run(task: Any, controller: Controller, split: str, threads: int | None) -> Any:
    return task.run(controller, split, threads=threads)


__all__ = ["default_chunk", "evaluate", "generation_costs", "train_costs"]
