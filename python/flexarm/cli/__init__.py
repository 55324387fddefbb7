"""The `flexarm` command. Each subcommand lives in its own module and registers itself through
`register(subparsers)`; errors the user can fix are reported as one line on stderr naming the
file and key, with exit status 2."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from . import analyze, animate, demo, plot, rollout
from .errors import UsageError

SUBCOMMANDS = [demo, rollout, analyze, plot, animate]

# issue 15: the controller benchmark (`flexarm bench`).
from . import bench as _bench  # noqa: E402

SUBCOMMANDS.append(_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexarm",
        description="Batch rollouts and analysis of flexible-link and underactuated manipulators.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"flexarm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"flexarm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        # A command that kept something (the parts of a chunked run) says what and how to
        # go on; otherwise nothing was written.
        message = str(exc) or "interrupted; no partial output was written"
        print(f"flexarm: {message}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # stdout closed early (`flexarm analyze SPEC | head`): not an error of ours. Point
        # stdout at /dev/null so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
