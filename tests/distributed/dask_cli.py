"""Running the real command in a subprocess (as `tests/cli` does, under a module name of its
own so that it cannot be confused with that folder's `conftest`)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path


def flexarm_cmd(*args: str | Path) -> list[str]:
    return [sys.executable, "-W", "error", "-m", "flexarm", *map(str, args)]


def default_sigint() -> None:
    # A child started from a background job may inherit SIGINT ignored; the interrupt test
    # needs Python's usual KeyboardInterrupt.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_cli(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        flexarm_cmd(*args), capture_output=True, text=True, timeout=timeout,
        preexec_fn=default_sigint,
    )  # fmt: skip
