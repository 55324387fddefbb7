"""`flexarm plot RESULTS.npz [-o PNG]`: the overview figure of a results file (time histories,
phase portraits, tip trajectories, metric histograms), from the file alone."""

from __future__ import annotations

import argparse
from pathlib import Path

from .._io import load_npz
from .errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="overview figure of a results file",
                       description="Time histories, phase portraits, tip trajectories and "
                       "metric histograms of RESULTS.npz, as a PNG.")  # fmt: skip
    p.add_argument("results", metavar="RESULTS.npz", help="written by `flexarm rollout`")
    p.add_argument("-o", "--out", metavar="PNG", help="figure (default: RESULTS.png)")
    p.add_argument("--shown", type=int, default=16, help="rollouts drawn in the line plots")
    p.set_defaults(run=run)


def read_results(path: Path) -> tuple[dict, dict]:
    """`(arrays, metadata)` of a results file; `UsageError` if it is not one."""
    import zipfile

    try:
        arrays, meta = load_npz(path)
    except FileNotFoundError as exc:
        raise UsageError(f"{path}: cannot read: no such file") from exc
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise UsageError(f"{path}: not a results file ({exc})") from exc
    missing = [k for k in ("t", "x", "u", "target") if k not in arrays]
    if missing or "model" not in meta:
        raise UsageError(f"{path}: not a results file of `flexarm rollout` (missing {missing})")
    return arrays, meta


def check_out(path: Path, option: str, suffix: str) -> None:

    if path.suffix.lower() != suffix:
        raise UsageError(f"{option}: expected a path ending in {suffix}, got {str(path)!r}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option}: output folder {str(folder)!r} does not exist")


def run(args: argparse.Namespace) -> int:
    from . import plots

    src = Path(args.results)
    out = Path(args.out) if args.out else src.with_suffix(".png")
    check_out(out, "-o", ".png")
    if args.shown < 1:
        raise UsageError(f"--shown = {args.shown}: expected an integer >= 1")
    arrays, meta = read_results(src)
    plots.overview(arrays, meta, out, shown=args.shown)
    print(f"wrote {out}")
    return 0
