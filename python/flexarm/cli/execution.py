"""Where `flexarm rollout` runs its chunks: the execution backends.

The command's chunk loop (`rollout.run_batch`) hands the chunks still to do to a backend and
writes each part as the backend yields it. `LocalBackend` runs them one after another in this
process (threads in Rust), as the command always did. `DaskBackend` submits each chunk as one
Dask task that runs the same chunk function on a worker and yields the parts in the order they
finish, so parts are written, the manifest updated and the progress bar advanced as chunks
complete anywhere on the cluster; `--resume` works the same for both (and across them: the
`[execution]` section is not part of the run's digest).

A chunk task carries only its own inputs (the chunk's models and initial states, the
controller, the settings), all pickled as descriptions and rebuilt on the worker, so its part
is the one a local run writes, bit for bit.

Selected by `[execution] backend = "local" | "dask"` (with `scheduler` or `local_workers`) or
on the command line: `--scheduler tcp://host:8786`, `--dask-local N`.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, Protocol

from .errors import UsageError
from .spec import Resolved

# (chunk index, first rollout, end rollout) of a chunk to run.
Chunk = tuple[int, int, int]
# `rollout._run_chunk(r, lo, hi, threads, progress_callback) -> part arrays`.
RunChunk = Callable[[Resolved, int, int, "int | None", Any], dict[str, Any]]


class Backend(Protocol):
    name: str

    def map_chunks(
        self, run_chunk: RunChunk, r: Resolved, todo: Iterable[Chunk], threads: int | None,
        progress: Any,
    ) -> Iterator[tuple[int, int, int, dict[str, Any]]]:  # fmt: skip
        """Runs every chunk of `todo`; yields `(index, lo, hi, part)` as each finishes."""
        ...


def add_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on the Dask scheduler at ADDRESS (tcp://host:8786, "
                       "or a scheduler file .json); overrides [execution]")  # fmt: skip
    group.add_argument("--dask-local", type=int, metavar="N",
                       help="run the chunks on a Dask LocalCluster of N worker processes "
                       "started for this run (for trying the Dask backend out)")  # fmt: skip


class LocalBackend:
    """The chunks one after another in this process, each on all the engine's threads."""

    name = "local"

    def map_chunks(
        self, run_chunk: RunChunk, r: Resolved, todo: Iterable[Chunk], threads: int | None,
        progress: Any,
    ) -> Iterator[tuple[int, int, int, dict[str, Any]]]:  # fmt: skip
        for i, lo, hi in todo:
            yield i, lo, hi, run_chunk(r, lo, hi, threads, progress.chunk_callback())


def chunk_view(r: Resolved, lo: int, hi: int) -> Resolved:
    """The part of `r` that rollouts `lo:hi` need, as a batch of its own (what a task ships)."""
    return dataclasses.replace(
        r, models=None if r.models is None else r.models[lo:hi], x0=r.x0[lo:hi],
        sweep_values=None, metadata={},
    )  # fmt: skip


@dataclasses.dataclass
class DaskBackend:
    """One Dask task per chunk on `client`'s cluster; parts come back as they finish."""

    client: Any
    retries: int
    threads: int | None  # engine threads per task when --threads is not given
    name: str = "dask"

    def map_chunks(
        self, run_chunk: RunChunk, r: Resolved, todo: Iterable[Chunk], threads: int | None,
        progress: Any,
    ) -> Iterator[tuple[int, int, int, dict[str, Any]]]:  # fmt: skip
        from flexarm.distributed import map_chunks

        per_task = self.threads if threads is None else threads
        tasks = (
            ((i, lo, hi), (chunk_view(r, lo, hi), 0, hi - lo, per_task, None)) for i, lo, hi in todo
        )
        for tag, part in map_chunks(self.client, run_chunk, tasks, retries=self.retries,
                                    name="flexarm-rollout-chunk"):  # fmt: skip
            i, lo, hi = tag  # type: ignore[misc]
            yield i, lo, hi, part


@contextlib.contextmanager
def open_backend(
    args: argparse.Namespace, spec: dict[str, Any], spec_path: Path
) -> Iterator[Backend]:
    """The backend the command line and `[execution]` ask for; a Dask client (and a
    LocalCluster it started) is closed on exit. A missing `distributed` package or an
    unreachable scheduler is a `UsageError` before any rollout runs."""
    ex = spec["execution"]
    scheduler: str | None = getattr(args, "scheduler", None)
    local_workers: int | None = getattr(args, "dask_local", None)
    where = "--scheduler" if scheduler is not None else "--dask-local"
    if local_workers is not None and local_workers < 1:
        raise UsageError(f"--dask-local = {local_workers}: expected an integer >= 1")
    if scheduler is None and local_workers is None:
        if ex["backend"] == "local":
            yield LocalBackend()
            return
        scheduler, local_workers = ex["scheduler"], ex["local_workers"]
        where = f"key 'execution.{'scheduler' if scheduler is not None else 'local_workers'}'"
        if scheduler is None and local_workers is None:
            raise UsageError(
                f"{spec_path}: key 'execution.backend': \"dask\" needs a scheduler: set "
                "'scheduler' (or 'local_workers') in [execution], or pass --scheduler "
                "ADDRESS or --dask-local N"
            )
    from flexarm import distributed as fd

    try:
        fd.require_distributed()
    except ImportError as exc:
        raise UsageError(f"{spec_path}: {where}: {exc}") from exc
    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(
                fd.connect(
                    scheduler, local_workers=local_workers, timeout=ex["connect_timeout"]
                )  # fmt: skip
            )
        except (ConnectionError, RuntimeError, OSError) as exc:  # unreachable, or failed to start
            raise UsageError(f"{spec_path}: {where}: {exc}") from exc
        threads = None if local_workers is None else fd.cpu_share(local_workers)
        yield DaskBackend(client, retries=ex["retries"], threads=threads)
