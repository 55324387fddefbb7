"""`flexarm plot -o` pointing at a folder: the figure goes inside it, named after the results
file; a folder that does not exist is one line naming `-o`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

import flexarm as fa
from flexarm.cli.errors import UsageError
from flexarm.cli.plot import figure_path


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    acro = fa.Acrobot.seed()
    x0 = np.tile(acro.upright(), (2, 1)) + [[0.01, 0, 0, 0], [-0.01, 0, 0, 0]]
    res = fa.rollout(acro, fa.controllers.ZeroInput(), x0, dt=0.01, steps=20)
    return res.save(tmp_path_factory.mktemp("saved") / "run.npz")


def test_plot_into_an_existing_folder(saved, tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir()
    proc = run_cli("plot", saved, "-o", figs)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"wrote {figs / 'run.png'}\n"
    assert [p.name for p in figs.iterdir()] == ["run.png"]
    assert (figs / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure_path_rules(tmp_path):
    src = Path("out") / "demo.npz"
    assert figure_path(src, None) == Path("out") / "demo.png"
    assert figure_path(src, str(tmp_path)) == tmp_path / "demo.png"
    assert figure_path(src, f"{tmp_path}/") == tmp_path / "demo.png"
    # A folder named like a figure is still a folder.
    odd = tmp_path / "odd.png"
    odd.mkdir()
    assert figure_path(src, str(odd)) == odd / "demo.png"
    assert figure_path(src, str(tmp_path / "a.png")) == tmp_path / "a.png"
    missing = tmp_path / "missing"
    with pytest.raises(UsageError, match=r"^-o: output folder '.*missing' does not exist$"):
        figure_path(src, f"{missing}/")
