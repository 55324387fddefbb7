"""`flexarm.distributed`: batches that outgrow one machine, on a Dask cluster.

```python
import flexarm as fa
from flexarm.distributed import connect, map_rollouts

with connect("tcp://scheduler:8786") as client:           # or connect(local_workers=2)
    res = map_rollouts(client, models, controller, x0, dt=0.002, steps=2500, chunk=256)
```

A batch is split into chunks of consecutive rollouts; each chunk is one Dask task that runs the
Rust engine on a worker (with the engine's threads inside the worker) and the results come back
as they finish. Rollouts are independent and deterministic, and a chunk's inputs (its models,
its initial states, the controller) depend only on the rollout indices, so the gathered result
equals `fa.rollout` of the whole batch bit for bit, whichever worker ran which chunk (on
workers of the same build and CPU target: `make setup PORTABLE=1` builds one binary for a
mixed cluster). A task that raised is re-run up to `retries` times; a task whose worker died is
re-run by the scheduler on another worker, with the same result.

Models and controllers travel by pickle: a model as its kind and resolved parameters, a
controller as its Python description; the native objects are rebuilt on the worker. A
`Callback` controller travels if its function can be pickled (Dask uses cloudpickle).

Dask is optional (`pip install flexarm[distributed]`); `import flexarm` does not import it, and
this module imports it only when a function here is called. `map_chunks` is the generic part
(any picklable function over chunks, streamed back in completion order) that the command
line's `[execution] backend = "dask"` and other batch runners build on.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import uuid
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from types import ModuleType
from typing import Any

import numpy as np

from .controllers import Controller
from .models import Model
from .rollout import RolloutResult, rollout

INSTALL_HINT = "pip install flexarm[distributed]"


def require_distributed() -> ModuleType:
    """The `distributed` package; `ImportError` saying how to install it if it is missing."""
    try:
        import distributed
    except ImportError as exc:
        raise ImportError(
            f"running on Dask needs the dask and distributed packages: {INSTALL_HINT}"
        ) from exc
    return distributed


@contextlib.contextmanager
def connect(
    scheduler: str | None = None,
    *,
    local_workers: int | None = None,
    threads_per_worker: int = 1,
    timeout: float = 10.0,
) -> Iterator[Any]:
    """A `distributed.Client` for the duration of a `with` block: connected to the scheduler
    at `scheduler` (`"tcp://host:8786"`, or a scheduler file's path ending in `.json`), or to a
    `LocalCluster` of `local_workers` worker processes started here (and stopped on exit).

    An unreachable scheduler raises `ConnectionError` naming the address after `timeout`
    seconds."""
    distributed = require_distributed()
    if (scheduler is None) == (local_workers is None):
        raise ValueError("give exactly one of scheduler (an address) or local_workers (a count)")
    if local_workers is not None:
        if (
            isinstance(local_workers, bool)
            or not isinstance(local_workers, int)
            or (local_workers < 1)
        ):
            raise ValueError(f"local_workers = {local_workers!r}: expected an integer >= 1")
        # The diagnostics server on a free port: the default one (8787) may be taken.
        cluster = distributed.LocalCluster(
            n_workers=local_workers, threads_per_worker=threads_per_worker, processes=True,
            dashboard_address=":0",
        )  # fmt: skip
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    assert scheduler is not None
    if not isinstance(scheduler, str) or not scheduler:
        raise ValueError(f"scheduler = {scheduler!r}: expected an address like tcp://host:8786")
    if not timeout > 0:
        raise ValueError(f"timeout = {timeout!r}: expected a number of seconds > 0")
    try:
        if scheduler.endswith(".json"):
            client = distributed.Client(scheduler_file=scheduler, timeout=timeout)
        else:
            client = distributed.Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConnectionError(
            f"could not reach the Dask scheduler at {scheduler} within {timeout:g} s ({exc}); "
            "is it running, and is the address right?"
        ) from exc
    with client:
        yield client


def split(n: int, chunk: int) -> list[tuple[int, int]]:
    """`[(lo, hi), ...]`: `n` rollouts in consecutive chunks of `chunk` (the last one shorter)."""
    if chunk < 1:
        raise ValueError(f"chunk = {chunk!r}: expected an integer >= 1")
    return [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]


def total_threads(client: Any) -> int:
    """Worker threads of the cluster now (at least 1)."""
    return max(1, sum(client.nthreads().values()))


# Task arguments and results travel as one pickle each (protocol 4: arrays in the stream, copied
# out on loading). Dask's own zero-copy serialization can hand over arrays that are read-only
# or not aligned to 8 bytes, which the native module does not accept.
_PROTOCOL = 4


def _run_pickled(blob: bytes) -> bytes:
    fn, args = pickle.loads(blob)
    return pickle.dumps(fn(*args), protocol=_PROTOCOL)


def map_chunks(
    client: Any,
    fn: Callable[..., Any],
    tasks: Iterable[tuple[Hashable, tuple[Any, ...]]],
    *,
    retries: int = 2,
    in_flight: int | None = None,
    name: str = "flexarm-chunk",
) -> Iterator[tuple[Hashable, Any]]:
    """Runs `fn(*args)` for every `(tag, args)` of `tasks` as Dask tasks and yields `(tag,
    result)` in the order they finish. At most `in_flight` tasks are submitted at a time, so
    the results waiting to be collected stay few (default: twice the cluster's threads at the
    time, at least 4, so a cluster that grows, e.g. Slurm jobs starting, gets more). A task
    that raised is re-run up to `retries` times, then its exception is raised here; leaving the
    loop early (an exception, Ctrl-C, `break`) cancels the tasks still pending."""
    distributed = require_distributed()
    import cloudpickle  # a dependency of distributed

    def top_up() -> None:
        window = in_flight if in_flight is not None else max(4, 2 * total_threads(client))
        while len(outstanding) < window and submit_next():
            pass

    run = uuid.uuid4().hex[:12]
    pending = iter(tasks)
    tags: dict[str, Hashable] = {}
    outstanding: dict[str, Any] = {}
    queue = distributed.as_completed()

    def submit_next() -> bool:
        try:
            tag, args = next(pending)
        except StopIteration:
            return False
        blob = cloudpickle.dumps((fn, args), protocol=_PROTOCOL)
        future = client.submit(_run_pickled, blob, key=f"{name}-{run}-{len(tags)}",
                               retries=retries, pure=False)  # fmt: skip
        tags[future.key] = tag
        outstanding[future.key] = future
        queue.add(future)
        return True

    try:
        top_up()
        for future in queue:
            result = pickle.loads(future.result())
            del outstanding[future.key]
            tag = tags[future.key]
            top_up()
            yield tag, result
    finally:
        if outstanding:
            client.cancel(list(outstanding.values()))


def _rollout_chunk(
    models: Model | list[Model], controller: Any, x0: np.ndarray, kwargs: dict[str, Any]
) -> RolloutResult:
    return rollout(models, controller, x0, **kwargs)


def map_rollouts(
    client: Any,
    model: Model | Sequence[Model],
    controller: Controller | Callable[[float, np.ndarray], Any],
    x0: Any,
    *,
    chunk: int = 1024,
    retries: int = 2,
    progress: Callable[[int, int], Any] | None = None,
    **rollout_kwargs: Any,
) -> RolloutResult:
    """`fa.rollout(model, controller, x0, **rollout_kwargs)` split over the workers of the Dask
    `client` in chunks of `chunk` rollouts, gathered into one `RolloutResult` equal to the
    local one bit for bit. `model` is one model or `N` models (one per rollout); `x0` is
    `(nx,)` or `(N, nx)`. `progress(done, total)` is called in this process as chunks finish
    (`done` counts finished rollouts over the whole cluster). `threads` in `rollout_kwargs`
    is per task (default: the engine's default on the worker, every core)."""
    x0 = np.asarray(x0, dtype=np.float64)
    if x0.ndim == 1:
        x0 = x0[None, :]
    n = int(x0.shape[0])
    if isinstance(chunk, bool) or not isinstance(chunk, int):
        raise TypeError(f"chunk must be an integer, got {type(chunk).__name__}")
    per_rollout = not isinstance(model, Model)
    if per_rollout:
        models = list(model)  # type: ignore[arg-type]
        if len(models) not in (1, n):
            raise ValueError(f"got {len(models)} models for {n} initial states: pass 1 or {n}")
        if len(models) == 1:
            model, per_rollout = models[0], False
    bounds = split(n, chunk)
    # Each chunk's rows keep their study-wide rollout indices (noise streams, population
    # members), so the gathered result is the one-batch result whatever the split.
    first = rollout_kwargs.pop("first_rollout", 0)
    study = rollout_kwargs.pop("study_rollouts", None)
    study = n if study is None and first == 0 else study
    tasks = (
        (i, (models[lo:hi] if per_rollout else model, controller, x0[lo:hi],
             {**rollout_kwargs, "first_rollout": first + lo, "study_rollouts": study}))
        for i, (lo, hi) in enumerate(bounds)
    )  # fmt: skip
    parts: dict[int, RolloutResult] = {}
    done = 0
    for i, part in map_chunks(client, _rollout_chunk, tasks, retries=retries,
                              name="flexarm-rollout"):  # fmt: skip
        parts[i] = part  # type: ignore[index]
        done += part.n_rollouts
        if progress is not None:
            progress(done, n)
    return concatenate([parts[i] for i in range(len(bounds))])


def concatenate(parts: Sequence[RolloutResult]) -> RolloutResult:
    """One `RolloutResult` from consecutive chunks of one batch (same times and outputs)."""
    first = parts[0]
    return RolloutResult(
        t=first.t,
        x=np.concatenate([p.x for p in parts]),
        u=np.concatenate([p.u for p in parts]),
        x_final=np.concatenate([p.x_final for p in parts]),
        status=np.concatenate([p.status for p in parts]),
        fail_step=np.concatenate([p.fail_step for p in parts]),
        dt=first.dt,
        record_every=first.record_every,
        y=np.concatenate([p.y for p in parts]),
        output_names=first.output_names,
    )


def cpu_share(workers: int) -> int:
    """Engine threads per task when `workers` single-threaded worker processes share this
    machine (at least 1)."""
    return max(1, (os.cpu_count() or 1) // max(1, workers))


__all__ = [
    "INSTALL_HINT",
    "concatenate",
    "connect",
    "cpu_share",
    "map_chunks",
    "map_rollouts",
    "require_distributed",
    "split",
    "total_threads",
]
