"""`flexarm plot RESULTS.npz [-o PNG]`: the overview figure of a results file (time histories
with the reference of a tracking task, every input, tip deflections, phase portraits, tip
trajectories, and for batches metric histograms and a success map), from the file alone."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="overview figure of a results file",
                       description="Time histories, phase portraits, tip trajectories and "
                       "metric histograms of RESULTS.npz, as a PNG.")  # fmt: skip
    p.add_argument("results", metavar="RESULTS.npz", help="written by `flexarm rollout`, "
                   "`flexarm demo` or `RolloutResult.save`")  # fmt: skip
    p.add_argument("-o", "--out", metavar="PNG", help="figure (default: RESULTS.png); in an "
                   "existing folder (or a path ending in /): RESULTS.png there")  # fmt: skip
    p.add_argument("--shown", type=int, default=16, help="rollouts drawn in the line plots")
    p.set_defaults(run=run)


def read_results(path: Path) -> tuple[dict, dict]:
    """`(arrays, metadata)` of a results file (any flexarm writes: `rollout`, `demo`,
    `RolloutResult.save`), read with bounded memory and checked
    (`flexarm.results.read_results`); `UsageError`, one line naming the file and the key, if
    it is not one."""
    from ..results import ResultsFileError
    from ..results import read_results as read

    try:
        return read(path)
    except FileNotFoundError as exc:
        raise UsageError(f"{path}: cannot read: no such file") from exc
    except ResultsFileError as exc:
        raise UsageError(str(exc)) from exc
    except OSError as exc:
        raise UsageError(f"{path}: cannot read ({exc})") from exc


def check_out(path: Path, option: str, suffix: str) -> None:

    if path.suffix.lower() != suffix:
        raise UsageError(f"{option}: expected a path ending in {suffix}, got {str(path)!r}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option}: output folder {str(folder)!r} does not exist")


def figure_path(src: Path, out: str | None) -> Path:
    """Where the figure of `src` goes: `out`, or `<out>/<src stem>.png` when `out` is an
    existing folder or ends in a path separator (a folder that must exist), or
    `<src>.png` beside the results file."""
    if out is None:
        return src.with_suffix(".png")
    if out.endswith(("/", os.sep)) or Path(out).is_dir():
        folder = Path(out)
        if not folder.is_dir():
            raise UsageError(f"-o: output folder {str(folder)!r} does not exist")
        return folder / src.with_suffix(".png").name
    return Path(out)


def run(args: argparse.Namespace) -> int:
    from . import plots

    src = Path(args.results)
    out = figure_path(src, args.out)
    check_out(out, "-o", ".png")
    if args.shown < 1:
        raise UsageError(f"--shown = {args.shown}: expected an integer >= 1")
    arrays, meta = read_results(src)
    plots.overview(arrays, meta, out, shown=args.shown)
    print(f"wrote {out}")
    return 0
