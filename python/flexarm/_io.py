"""Result files that are complete or absent: written to a temporary file in the target folder,
flushed to disk, then renamed over the target (atomic on POSIX). Files get the permissions
the user's umask gives a new file (as `open` would), not `mkstemp`'s 0600. A temporary file
left by a killed writer (its process gone) is removed by the next write to the same target."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np


def _umask() -> int:
    # Reading the umask means setting it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _temp_prefix(target: Path) -> str:
    return f".{target.name}.{os.getpid()}."


def clean_stale_temps(target: str | os.PathLike[str]) -> list[Path]:
    """Removes temporary files of earlier writes to `target` whose writer process is gone
    (killed mid-write); returns them. Temporaries of a live writer are kept."""
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    removed = []
    for tmp in folder.glob(f".{target.name}.*.tmp"):
        pid = tmp.name[len(target.name) + 2 :].split(".", 1)[0]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
            continue  # still running (or not ours to judge)
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def _write_temp(target: Path, write: Callable[[IO[bytes]], None]) -> Path:
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(
            f"output folder {str(folder)!r} does not exist (for {str(target)!r})"
        )
    if target.is_dir():
        raise IsADirectoryError(f"{str(target)!r} is a directory, not a file")
    clean_stale_temps(target)
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(target), suffix=".tmp", dir=folder)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]) -> Path:
    """Calls `write(file)` on a temporary file next to `path`, then renames it to `path`.

    `FileNotFoundError` names the folder if it does not exist, `IsADirectoryError` if `path`
    is a directory. On any error (including KeyboardInterrupt) the temporary file is removed
    and `path` is left untouched.
    """
    return atomic_write_many([(path, write)])[0]


def atomic_write_many(
    items: Sequence[tuple[str | os.PathLike[str], Callable[[IO[bytes]], None]]],
) -> list[Path]:
    """Writes several files so that a reader never sees a mix of old and new ones: every
    temporary is written first; then the old versions of all but the last target are
    removed, the last target (the primary file) is renamed into place, and the others after
    it. A kill in between leaves the new primary file without its companions (or the old
    primary file alone), never a new companion beside an old primary file."""
    targets = [Path(p) for p, _ in items]
    temps: list[Path] = []
    try:
        for target, (_, write) in zip(targets, items, strict=True):
            temps.append(_write_temp(target, write))
        for target in targets[:-1]:
            target.unlink(missing_ok=True)
        os.replace(temps[-1], targets[-1])
        for tmp, target in zip(temps[:-1], targets[:-1], strict=True):
            os.replace(tmp, target)
    except BaseException:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
    return targets


def npz_writer(metadata: dict[str, Any], **arrays: np.ndarray) -> Callable[[IO[bytes]], None]:
    """A `write(file)` for `atomic_write` that writes arrays and a JSON `metadata` entry."""
    payload = dict(arrays)
    payload["metadata"] = np.array(json.dumps(metadata, sort_keys=True, default=str))

    def write(handle: IO[bytes]) -> None:
        np.savez_compressed(handle, **payload)

    return write


def save_npz(path: str | os.PathLike[str], metadata: dict[str, Any], **arrays: np.ndarray) -> Path:
    """Writes arrays and a JSON `metadata` entry to an `.npz`, atomically."""
    return atomic_write(path, npz_writer(metadata, **arrays))


def load_npz(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Reads an `.npz` written by `save_npz`: `(arrays, metadata)`."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k != "metadata"}
        metadata = json.loads(str(data["metadata"])) if "metadata" in data.files else {}
    return arrays, metadata
