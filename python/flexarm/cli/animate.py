"""`flexarm animate RESULTS.npz -o GIF`: the arm moving, in real time by default, drawn from
the stored states with the model's own geometry (matplotlib + PillowWriter)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("animate", help="GIF of the arm moving",
                       description="Animate rollouts of RESULTS.npz as a GIF.")  # fmt: skip
    p.add_argument("results", metavar="RESULTS.npz", help="written by `flexarm rollout`, "
                   "`flexarm demo` or `RolloutResult.save`")  # fmt: skip
    p.add_argument("-o", "--out", metavar="GIF", required=True, help="animation file (.gif)")
    p.add_argument("--rollouts", default="0", metavar="I,J,...",
                   help="indices of the rollouts drawn together (default: 0)")  # fmt: skip
    p.add_argument("--fps", type=int, default=20, help="frames per second of the GIF")
    p.add_argument("--frames", type=int, default=None,
                   help="at most this many frames (default: as many as real time needs at "
                   "--fps; fewer play faster, and the title says how much)")  # fmt: skip
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from . import plots
    from .plot import check_out, read_results

    out = Path(args.out)
    check_out(out, "-o", ".gif")
    try:
        indices = [int(v) for v in args.rollouts.split(",")]
    except ValueError as exc:
        raise UsageError(f"--rollouts = {args.rollouts!r}: expected integers like 0,3,7") from exc
    if args.fps < 1 or (args.frames is not None and args.frames < 2):
        raise UsageError("--fps must be >= 1 and --frames >= 2")
    arrays, meta = read_results(Path(args.results))
    n = arrays["x"].shape[0]
    bad = [i for i in indices if not 0 <= i < n]
    if bad:
        raise UsageError(f"--rollouts: index {bad[0]} out of range (the file has {n} rollouts)")
    path, frames = plots.animate(arrays, meta, out, indices, fps=args.fps, max_frames=args.frames)
    print(f"wrote {path} ({frames} frames), {args.fps} frames/s")
    return 0
