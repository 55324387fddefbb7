"""The benchmark tasks (issue 15): every task runs the untuned start of each of its families
on a few plants, records finite metrics, and keeps its plant sets seeded; the comparison
report and `flexarm bench run` write their tables and plots."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from flexarm import bench
from flexarm.cli import main

pytest.importorskip("cma")


@pytest.mark.parametrize("name", sorted(bench.TASKS))
def test_every_task_runs_every_family_start(name) -> None:
    task = bench.task(name)
    assert task.version >= 1 and task.doc and "Sensors" in task.doc
    short = task.replace(n_train=2, n_eval=2, steps=min(task.steps, 200))
    families = [bench.family(short, f) for f in bench.FAMILIES[task.name]]
    ev = short.run([f.build(f.start) for f in families], "eval", threads=1)
    n = len(families) * 2
    assert ev.cost.shape == (n,) and np.isfinite(ev.cost).all()
    assert set(short.weights) <= set(ev.metrics)
    assert ev.result.ok.all()
    # The task's torque limit holds for every family.
    assert np.nanmax(np.abs(ev.result.u)) <= task.u_max
    for v in ev.metrics.values():
        assert np.asarray(v).shape == (n,)


def test_balance_pulses_are_the_velocity_jump_of_the_impulse() -> None:
    task = bench.task("acrobot_balance").replace(n_eval=4)
    plants = task.plants("eval")
    for i, model in enumerate(plants.models):
        q = plants.x0[i, :2]
        np.testing.assert_allclose(q, [np.pi, 0.0])
        j = [plants.params["impulse_1"][i], plants.params["impulse_2"][i]]
        np.testing.assert_allclose(model.mass_matrix(q) @ plants.x0[i, 2:], j, atol=1e-12)


def test_comparison_report_and_command(tmp_path, capsys) -> None:
    out = tmp_path / "cmp"
    argv = [
        "bench",
        "run",
        "flexible_rest_to_rest",
        "--controllers",
        "pd,fuzzy",
        "--budget",
        "16",
        "--seeds",
        "0",
        "1",
        "--n-train",
        "2",
        "--n-eval",
        "3",
        "-o",
        str(out),
        "--quiet",
        "--threads",
        "1",
    ]
    assert main(argv) == 0
    table = pq.read_table(out / "rollouts.parquet").to_pydict()
    # untuned + 2 seeds, 3 evaluation rollouts each, for 2 families
    assert len(table["cost"]) == 2 * 3 * 3
    assert set(table["controller"]) == {"pd", "fuzzy"}
    assert set(table["seed"]) == {-1, 0, 1} and set(table["tuning_budget"]) == {0, 16}
    for col in (
        "task",
        "stage",
        "rollout",
        "settling_time",
        "tip_vibration",
        "peak_torque",
        "success",
        "status",
        "plant_tip_mass",
    ):
        assert col in table
    summary = pq.read_table(out / "summary.parquet").to_pylist()
    assert {(r["controller"], r["stage"]) for r in summary} == {
        ("pd", "untuned"),
        ("pd", "tuned"),
        ("fuzzy", "untuned"),
        ("fuzzy", "tuned"),
    }
    for name in ("summary.md", "tuning.json", "metrics.png", "trajectories.png"):
        assert (out / name).stat().st_size > 0
    assert "| pd | tuned |" in capsys.readouterr().out
    assert main(["bench", "run", "nope", "--controllers", "pd"]) == 2
    assert (
        main(
            [
                "bench",
                "run",
                "flexible_rest_to_rest",
                "--controllers",
                "lqr",
                "-o",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    assert "not defined for task" in capsys.readouterr().err
    assert main(["bench", "list"]) == 0
