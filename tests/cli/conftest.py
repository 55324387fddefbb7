"""The `cli` fixture of the command-line tests: every test drives the real command,
`python -W error -m flexarm ...`, in a subprocess (the runner, the example folder and the
specs are in `tests/helpers.py`)."""

from __future__ import annotations

import pytest
from helpers import run_cli


@pytest.fixture
def cli():
    return run_cli
