"""`flexarm rollout SPEC.toml`: validate a spec, run its batch, print a summary, write results.

Files (each written atomically: complete or absent):
- `OUT.npz`: arrays `t (T,)`, `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`,
  `status (N,)`, `fail_step (N,)`, `x0 (N, nx)`, `target (nx,)`, `sweep_values (N,)` (sweeps),
  `metric_<name> (N,)`, and `metadata` (JSON: the validated spec, the resolved model
  parameters and controller gains, rollout settings, seeds, versions).
- `OUT.metrics.parquet`: one row per rollout (index, status, swept parameter, initial state,
  metrics); with `[output] format = "dataset"` instead the folder `OUT.metrics/`, a Parquet
  dataset of one file per chunk (`chunk-00000.parquet`, ...; `pandas.read_parquet(folder)`
  or `pyarrow.dataset.dataset(folder)` read it as one table).
- `[output] keep_trajectories` (a count `k`: the first `k` rollouts, or a list of indices)
  keeps `x`, `u`, `y` in `OUT.npz` for those rollouts only, in the order given, with their
  indices in `kept (K,)`; the other arrays stay one row per rollout.
- While running, when the batch has more than one chunk (`[output] chunk`): `OUT.parts/`
  holds `part-00000.npz`, ... (one per finished chunk) and `manifest.json`. `--resume` reuses
  the finished chunks; after the merge the folder is removed. Rollouts are independent and
  bit-for-bit deterministic, so a resumed run equals an uninterrupted one.
"""

from __future__ import annotations

import argparse
import errno
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import IO, Any

import numpy as np

import flexarm as fa

from .._io import atomic_write, atomic_write_many, load_npz, npz_writer, save_npz
from ..results import input_unit
from . import execution
from . import metrics as mx
from .errors import UsageError
from .spec import Resolved, SpecError, load

ARRAYS = ("x", "u", "x_final", "status", "fail_step", "y")
# Columns of `y` (the outputs the engine records for the metrics) by output name.
OUTPUT_COLUMNS = {"tip_position": ("tip_x", "tip_y"),
                  "energy": ("kinetic_energy", "potential_energy")}  # fmt: skip


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rollout",
        help="run the batch described by a TOML spec",
        description="Validate SPEC.toml, run its rollouts, print a summary and write "
        "OUT.npz and OUT.metrics.parquet. The spec schema: `python -m pydoc "
        "flexarm.cli.spec`; examples in the repository's examples/ folder.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="run specification")
    p.add_argument("-o", "--out", metavar="OUT.npz", help="results file (default: [output] "
                   "path, else SPEC.npz in the current folder)")  # fmt: skip
    p.add_argument("--threads", type=int, default=None, help="worker threads (default: all)")
    p.add_argument("--plot", metavar="PNG", help="also write an overview figure")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--resume", action="store_true", help="finish an interrupted chunked run")
    execution.add_arguments(p)
    p.set_defaults(run=run)


def check_write_target(path: Path, prefix: str, create_folder: bool = False) -> None:
    """`UsageError` (one line, naming `prefix`) unless `path` can be written: its folder
    exists (or is created, with `create_folder`) and is writable, and `path` is not a
    directory. Checked before the run, so a bad target does not cost a whole batch."""
    folder = path.parent if str(path.parent) else Path(".")
    if create_folder and not folder.exists():
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(
                f"{prefix}: cannot create the output folder {str(folder)!r}: {exc.strerror or exc}"
            ) from exc
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{prefix}: the output folder {str(folder)!r} is a file, not a folder")
    if not folder.is_dir():
        raise UsageError(f"{prefix}: output folder {str(folder)!r} does not exist")
    if path.is_dir():
        raise UsageError(f"{prefix}: {str(path)!r} is a directory, not a file")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{prefix}: the output folder {str(folder)!r} is not writable")


def output_paths(args: argparse.Namespace, spec: dict[str, Any], spec_path: Path) -> Path:
    """The results path (checked: `.npz`, a writable folder, created if missing, as `demo -o`
    does; neither it nor the metrics file a directory)."""

    if args.out is not None:
        out, where = Path(args.out), "-o"
    elif spec["output"]["path"] is not None:
        out, where = Path(spec["output"]["path"]), "key 'output.path'"
    else:
        out, where = Path(spec_path.stem + ".npz"), "the default output"
    prefix = f"{spec_path}: {where}" if where.startswith("key") else where
    if out.suffix != ".npz":
        raise UsageError(f"{prefix}: expected a path ending in .npz, got {str(out)!r}")
    check_write_target(out, prefix, create_folder=True)
    check_write_target(metrics_path(out), prefix)
    dataset = dataset_dir(out)
    if dataset.exists() and not dataset.is_dir():
        raise UsageError(
            f"{prefix}: {str(dataset)!r} (where a metrics dataset goes) is a file, not a "
            "folder: remove it"
        )
    parts = parts_dir(out)
    if parts.exists() and not parts.is_dir():
        raise UsageError(
            f"{prefix}: {str(parts)!r} (where the parts of a chunked run go) is a file, not a "
            "folder: remove it"
        )
    return out


def metrics_path(out: Path) -> Path:
    return out.with_name(out.stem + ".metrics.parquet")


def dataset_dir(out: Path) -> Path:
    """The metrics dataset folder of `[output] format = "dataset"`."""
    return out.with_name(out.stem + ".metrics")


def kept_indices(r: Resolved, spec_path: Path) -> np.ndarray | None:
    """The rollouts whose trajectories `OUT.npz` keeps (`None`: every one)."""
    keep = r.spec["output"].get("keep_trajectories")
    if keep is None:
        return None
    if isinstance(keep, int):
        return np.arange(min(keep, r.n), dtype=np.int64)
    bad = [i for i in keep if i >= r.n]
    if bad:
        raise UsageError(
            f"{spec_path}: key 'output.keep_trajectories': rollout {bad[0]} does not exist "
            f"(the batch has {r.n} rollouts, indices 0..{r.n - 1})"
        )
    return np.asarray(keep, dtype=np.int64)


def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


class Progress:
    """A tqdm bar on stderr over all rollouts (chunks included), with steps/s."""

    def __init__(self, total: int, steps: int, done: int, enabled: bool) -> None:
        from tqdm import tqdm

        self.steps = steps
        self.offset = done
        self.start_done = done
        self.t0 = time.perf_counter()
        self.bar = tqdm(
            total=total, initial=done, unit="rollout", file=sys.stderr, disable=not enabled,
            dynamic_ncols=True, desc="rollouts", smoothing=0.1,
        )  # fmt: skip

    def chunk_callback(self) -> Any:
        """Progress inside a chunk: shown beside the bar, which counts only what is kept (the
        rollouts of finished chunks, saved in the parts folder)."""

        def cb(done: int, total: int) -> None:
            if not self.bar.disable:
                self.bar.set_description_str(f"rollouts (chunk {done}/{total})", refresh=False)
                self.update(self.offset)

        return cb

    def update(self, done: int) -> None:
        if self.bar.disable:
            return
        elapsed = time.perf_counter() - self.t0
        if elapsed > 0:
            rate = (done - self.start_done) * self.steps / elapsed
            self.bar.set_postfix_str(f"{rate / 1e6:.2f}M steps/s", refresh=False)
        self.bar.n = done
        self.bar.refresh()

    def chunk_done(self, size: int) -> None:
        self.offset += size
        self.update(self.offset)

    def close(self) -> None:
        self.bar.close()


def recorded_outputs(r: Resolved) -> list[str]:
    """The outputs the metrics need: the tip position (if the model has one) and, for a
    passive run, the energy."""
    try:
        r.model.output(r.target, "tip_position")
        names = ["tip_position"]
    except (ValueError, RuntimeError):
        names = []
    return names + (["energy"] if r.passive else [])


def _run_chunk(r: Resolved, lo: int, hi: int, threads: int | None, cb: Any) -> dict[str, Any]:
    try:
        res = fa.rollout(
            r.models_for(lo, hi), r.controller, r.x0[lo:hi], threads=threads, progress=cb,
            outputs=recorded_outputs(r), first_rollout=lo, study_rollouts=r.n,
            **r.rollout_kwargs,
        )  # fmt: skip
    except (ValueError, TypeError, MemoryError) as exc:
        raise UsageError(f"the rollout failed: {exc}") from exc
    return {
        "t": res.t,
        "x": res.x,
        "u": res.u,
        "x_final": res.x_final,
        "status": res.status.astype("U16"),
        "fail_step": res.fail_step,
        "y": res.y,
        "output_names": np.array(res.output_names, dtype="U32"),
    }


def _write_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    text = json.dumps(manifest, indent=1, sort_keys=True).encode()

    def write(handle: IO[bytes]) -> None:
        handle.write(text)

    atomic_write(folder / "manifest.json", write)


def _fresh_start(folder: Path) -> str:
    return f"remove {folder} and run without --resume to start afresh"


def _finished_parts(
    folder: Path, manifest: dict[str, Any], spec_path: Path, bounds: list[tuple[int, int]]
) -> list[int]:
    """The chunks a resumed run may reuse, each part checked (readable, no pickles, its
    `lo`/`hi` and sizes those of the chunking); `UsageError` saying what is wrong otherwise."""
    if not folder.is_dir():
        raise UsageError(f"{spec_path}: --resume: {folder} is not a folder; {_fresh_start(folder)}")
    try:
        old = json.loads((folder / "manifest.json").read_text())
    except FileNotFoundError:
        return []
    except (OSError, ValueError) as exc:
        raise UsageError(
            f"{spec_path}: --resume: {folder}/manifest.json is unreadable ({exc}); "
            f"{_fresh_start(folder)}"
        ) from exc
    if not isinstance(old, dict):
        raise UsageError(
            f"{spec_path}: --resume: {folder}/manifest.json is not a JSON object; "
            f"{_fresh_start(folder)}"
        )
    for key in ("spec_sha256", "n_rollouts", "chunk"):
        if old.get(key) != manifest[key]:
            raise UsageError(
                f"{spec_path}: --resume: {folder} was written for a different run ({key} "
                "differs); remove it to start afresh"
            )
    done = old.get("done", [])
    if not isinstance(done, list) or not all(
        isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(bounds) for i in done
    ):
        raise UsageError(
            f"{spec_path}: --resume: {folder}/manifest.json: 'done' = {done!r} is not a list "
            f"of chunk numbers 0..{len(bounds) - 1}; {_fresh_start(folder)}"
        )
    kept = []
    for i in sorted(set(done)):
        part = folder / f"part-{i:05d}.npz"
        if not part.exists():
            continue  # listed, then lost: run it again
        lo, hi = bounds[i]
        try:
            if not part.is_file():
                raise ValueError("not a file")
            arrays, meta = load_npz(part)
            if (meta.get("lo"), meta.get("hi")) != (lo, hi) or any(
                arrays[k].shape[:1] != (hi - lo,) for k in ARRAYS
            ):
                raise ValueError(f"it does not hold rollouts {lo}..{hi - 1}")
        except (OSError, ValueError, KeyError, EOFError, TypeError, RuntimeError) as exc:
            # `allow_pickle=False` refuses a pickled part with ValueError.
            raise UsageError(
                f"{spec_path}: --resume: {part} is corrupt ({exc}); {_fresh_start(folder)}"
            ) from exc
        except Exception as exc:  # noqa: BLE001 (zipfile/numpy raise many kinds on bad bytes)
            raise UsageError(
                f"{spec_path}: --resume: {part} is corrupt ({type(exc).__name__}: {exc}); "
                f"{_fresh_start(folder)}"
            ) from exc
        kept.append(i)
    return kept


def run_batch(
    r: Resolved, out: Path, spec_path: Path, args: argparse.Namespace,
    backend: execution.Backend | None = None,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Runs every chunk (reusing finished parts on --resume) on `backend` (default: here) and
    returns the merged arrays."""
    backend = execution.LocalBackend() if backend is None else backend

    n = r.n
    chunk = r.spec["output"]["chunk"]
    bounds = [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]
    enabled = not args.quiet and sys.stderr.isatty()
    steps = r.rollout_kwargs["steps"]

    if len(bounds) == 1:
        progress = Progress(n, steps, 0, enabled)
        try:
            for *_, part in backend.map_chunks(_run_chunk, r, [(0, 0, n)], args.threads, progress):
                return part
            raise AssertionError("the backend returned no chunk")  # pragma: no cover
        finally:
            progress.close()

    folder = parts_dir(out)
    manifest = {
        "spec_sha256": r.metadata["spec_sha256"], "n_rollouts": n, "chunk": chunk,
        "n_chunks": len(bounds), "done": [],
    }  # fmt: skip
    if folder.exists() and not args.resume:
        raise UsageError(
            f"{folder} holds the parts of an interrupted run: pass --resume to finish it, "
            "or remove the folder"
        )
    done = _finished_parts(folder, manifest, spec_path, bounds) if folder.exists() else []
    folder.mkdir(exist_ok=True)
    manifest["done"] = sorted(done)
    _write_manifest(folder, manifest)

    done_rollouts = sum(hi - lo for i, (lo, hi) in enumerate(bounds) if i in done)
    if done and not args.quiet:
        print(f"flexarm: resuming: {len(done)} of {len(bounds)} chunks already done",
              file=sys.stderr)  # fmt: skip
    progress = Progress(n, steps, done_rollouts, enabled)
    try:
        todo = [(i, lo, hi) for i, (lo, hi) in enumerate(bounds) if i not in done]
        # Parts arrive in the order they finish (any order on Dask).
        for i, lo, hi, part in backend.map_chunks(_run_chunk, r, todo, args.threads, progress):
            save_npz(folder / f"part-{i:05d}.npz", {"chunk": i, "lo": lo, "hi": hi}, **part)
            manifest["done"] = sorted([*manifest["done"], i])
            _write_manifest(folder, manifest)
            progress.chunk_done(hi - lo)
    except KeyboardInterrupt:
        progress.close()
        kept = manifest["done"]
        kept_rollouts = sum(hi - lo for i, (lo, hi) in enumerate(bounds) if i in kept)
        raise Interrupted(
            f"interrupted; kept {len(kept)} of {len(bounds)} chunks ({kept_rollouts} of {n} "
            f"rollouts) in {folder}: run the same command with --resume to finish"
        ) from None
    finally:
        progress.close()

    pieces: list[dict[str, np.ndarray]] = []
    for i, (lo, hi) in enumerate(bounds):
        arrays, meta = load_npz(folder / f"part-{i:05d}.npz")
        if (meta.get("lo"), meta.get("hi")) != (lo, hi) or arrays["x"].shape[0] != hi - lo:
            raise UsageError(f"{folder}: part {i} does not match the chunking; remove the folder")
        pieces.append(arrays)
    merged = {k: np.concatenate([p[k] for p in pieces]) for k in ARRAYS}
    merged["t"] = pieces[0]["t"]
    merged["output_names"] = pieces[0]["output_names"]
    return merged


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a chunked run, with what was kept and how to resume."""


def output_of(arrays: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    """`(N, T, k)` recorded output `name` (`tip_position`, `energy`) from `y`, if recorded."""
    labels = [str(v) for v in arrays.get("output_names", [])]
    columns = OUTPUT_COLUMNS[name]
    if columns[0] not in labels:
        return None
    first = labels.index(columns[0])
    return arrays["y"][..., first : first + len(columns)]


def compute_metrics(r: Resolved, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    model = r.model
    energy = output_of(arrays, "energy") if r.passive else None
    return mx.compute(
        arrays["t"], arrays["x"], arrays["u"], arrays["status"], r.target,
        nq=model.nq, n_joints=model.n_joints, options=r.spec["metrics"],
        tip=output_of(arrays, "tip_position"), energy=energy,
        deflection=mx.final_tip_deflection(_natives(r), arrays["x"][:, -1]),
    )  # fmt: skip


def _natives(r: Resolved) -> Any:
    return r.model.native if r.models is None else [m.native for m in r.models]


def metrics_table(r: Resolved, arrays: dict[str, np.ndarray], values: dict[str, np.ndarray]):
    import pyarrow as pa

    cols: dict[str, Any] = {
        "rollout": pa.array(np.arange(r.n, dtype=np.int64)),
        "status": pa.array(arrays["status"].tolist(), type=pa.string()),
        "fail_step": pa.array(arrays["fail_step"].astype(np.int64)),
    }
    if r.sweep_values is not None:
        cols[r.spec["sweep"]["parameter"]] = pa.array(r.sweep_values)
    for j, name in enumerate(r.model.state_names()):
        cols[f"x0_{name}"] = pa.array(r.x0[:, j])
    for name, v in values.items():
        cols[name] = pa.array(v)
    meta = {"flexarm.spec_sha256": r.metadata["spec_sha256"]}
    return pa.table(cols, metadata=meta)


def _write_dataset(r: Resolved, out: Path, table: Any, npz: Any) -> None:
    """The metrics as one Parquet file per chunk in `OUT.metrics/`, beside `OUT.npz`, in the
    order of `atomic_write_many`: the new folder is written under a temporary name, the old
    one removed, `OUT.npz` renamed into place, then the folder; a kill never leaves a new
    dataset beside an old or missing `.npz`."""
    import pyarrow.parquet as pq

    final = dataset_dir(out)
    temp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    shutil.rmtree(temp, ignore_errors=True)
    chunk = r.spec["output"]["chunk"]
    try:
        temp.mkdir()
        for i, lo in enumerate(range(0, r.n, chunk)):
            pq.write_table(table.slice(lo, min(chunk, r.n - lo)), temp / f"chunk-{i:05d}.parquet")
        shutil.rmtree(final, ignore_errors=True)
        metrics_path(out).unlink(missing_ok=True)
        atomic_write(out, npz)
        os.replace(temp, final)
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise


def write_results(
    r: Resolved, out: Path, arrays: dict[str, np.ndarray], values: dict[str, np.ndarray],
    metadata: dict[str, Any], keep: np.ndarray | None = None,
) -> tuple[Path, Path]:  # fmt: skip
    import pyarrow.parquet as pq

    # A content id: the same run gives the same id (a resumed run equals an uninterrupted
    # one, metadata included), a different run a different one.
    digest = hashlib.sha256(str(r.metadata["spec_sha256"]).encode())
    for key in ("x_final", "fail_step", "status"):
        digest.update(np.ascontiguousarray(arrays[key]).tobytes())
    run_id = digest.hexdigest()[:32]
    table = metrics_table(r, arrays, values)
    table = table.replace_schema_metadata({**table.schema.metadata, b"flexarm.run_id": run_id})
    pq_path = metrics_path(out)
    extra = {"x0": r.x0, "target": r.target}
    if r.sweep_values is not None:
        extra["sweep_values"] = r.sweep_values
    extra.update({f"metric_{k}": v for k, v in values.items()})
    saved = {k: arrays[k] for k in ("t", *ARRAYS, "output_names")}
    if keep is not None:
        for k in ("x", "u", "y"):
            saved[k] = np.ascontiguousarray(saved[k][keep])
        extra["kept"] = keep
    npz = npz_writer({**metadata, "run_id": run_id}, **saved, **extra)
    # Both files carry `run_id`; the `.npz` (the primary file) is renamed into place first,
    # after the old metrics table is removed, so a kill never leaves a new table beside an old
    # or missing `.npz`.
    try:
        if r.spec["output"]["format"] == "dataset":
            _write_dataset(r, out, table, npz)
            return out, dataset_dir(out)
        atomic_write_many([(pq_path, lambda handle: pq.write_table(table, handle)), (out, npz)])
        shutil.rmtree(dataset_dir(out), ignore_errors=True)  # a dataset of an earlier run
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise UsageError(
                f"cannot write {out}: the disk is full (no file was changed; free some space "
                "and run again)"
            ) from exc
        raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from exc
    return out, pq_path


def run(args: argparse.Namespace) -> int:

    spec_path = Path(args.spec)
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads = {args.threads}: expected an integer >= 1")
    try:
        r = load(spec_path)
    except SpecError as exc:
        raise UsageError(f"{spec_path}: {exc}") from exc
    out = output_paths(args, r.spec, spec_path)
    keep = kept_indices(r, spec_path)
    if args.plot is not None:
        check_write_target(Path(args.plot), "--plot")
        if keep is not None:
            raise UsageError(
                f"{spec_path}: --plot draws every rollout's trajectory: remove "
                "'output.keep_trajectories' or --plot"
            )

    sim = r.spec["simulation"]
    if not args.quiet:
        sweep = r.spec["sweep"]
        what = f", sweep over {sweep['parameter']}" if sweep else ""
        m = r.spec["model"]
        name = m["kind"] + (f".{m['preset']}" if m["preset"] else "")
        print(
            f"flexarm rollout: {spec_path}: {r.n} rollouts, model {name}"
            f"{what}, {sim['integrator']}, dt = {sim['dt']} s, {sim['steps']} steps "
            f"({sim['steps'] * sim['dt']:.4g} s)",
            file=sys.stderr,
        )
    start = time.perf_counter()
    with execution.open_backend(args, r.spec, spec_path) as backend:
        arrays = run_batch(r, out, spec_path, args, backend)
    wall = time.perf_counter() - start
    values = compute_metrics(r, arrays)
    metadata = dict(r.metadata)
    metadata["spec_path"] = str(spec_path)
    metadata["command"] = ["flexarm", "rollout", *sys.argv[2:]] if sys.argv else []
    _, table_path = write_results(r, out, arrays, values, metadata, keep)
    shutil.rmtree(parts_dir(out), ignore_errors=True)

    statuses, counts = np.unique(arrays["status"], return_counts=True)
    print(f"{r.n} rollouts in {wall:.2f} s; status: "
          + ", ".join(f"{s} {c}" for s, c in zip(statuses, counts, strict=True)))  # fmt: skip
    print(mx.format_summary(mx.summarize(values, input_unit(r.model)), r.n))
    print(f"wrote {out} and {table_path}")
    if args.plot is not None:
        from . import plots

        loaded, meta = load_npz(out)
        plots.overview(loaded, meta, Path(args.plot))
        print(f"wrote {args.plot}")
    return 0
