"""`flexarm.tune` on the benchmark tasks (issue 15): tuning improves on the untuned start on
the evaluation set, a seed fixes the run bit for bit (threads 1 and 2), the evaluation set is
never touched while tuning, a stopped run resumes to the same result, bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm import bench
from flexarm import controllers as C
from flexarm.bench.task import Task
from flexarm.errors import ParameterError
from flexarm.tune import Family, tune

pytest.importorskip("cma")


def small_link(**changes) -> Task:
    return bench.task("flexible_rest_to_rest").replace(**{"n_train": 4, "n_eval": 8, **changes})


def test_tuned_pd_beats_the_untuned_start_on_the_evaluation_set() -> None:
    task = small_link()
    fam = bench.family(task, "pd")
    res = tune(fam, task, 4 * 6 * 4, method="cma", seed=0, population=6, progress=False)
    assert res.n_rollouts == 96 and res.generations == 4
    before = task.run(fam.build(fam.start), "eval")
    after = task.run(fam.build(res.best), "eval")
    # The untuned PD (kp = 2, kd = 1) is sluggish and rings; the tuned one settles: a margin
    # of a factor 2 on the median evaluation cost (measured: ratio 0.16 for seed 0, at most
    # 0.26 over seeds 0-2 with this budget).
    assert np.median(after.cost) < 0.5 * np.median(before.cost)
    assert after.success.mean() > before.success.mean()


@pytest.mark.parametrize("method", ["cma", "de", "random"])
def test_same_seed_gives_the_same_result_bit_for_bit_for_any_thread_count(method) -> None:
    task = small_link(n_train=2, steps=300)
    fam = bench.family(task, "strain_pd")
    pop = 5
    runs = [
        tune(
            fam, task, 2 * pop * 2, method=method, seed=7, population=pop, threads=t, progress=False
        )
        for t in (1, 2, 1)
    ]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.candidates, runs[0].candidates)
        np.testing.assert_array_equal(r.costs, runs[0].costs)
        np.testing.assert_array_equal(r.best, runs[0].best)
    other = tune(fam, task, 2 * pop * 2, method=method, seed=8, population=pop, progress=False)
    assert not np.array_equal(other.candidates, runs[0].candidates)


# Each way the engine runs a generation: a population of MLPs in the SIMD lanes, and members
# behind the sensor noise, quantization and delay wrappers of a version 2 task (no lane form:
# one rollout at a time). (strain_pd above: a population of saturated state feedbacks.)
@pytest.mark.parametrize(
    ("task_name", "family"), [("flexible_rest_to_rest", "mlp"), ("flexible_rest_to_rest@v2", "pd")]
)
def test_threads_1_and_2_tune_to_the_same_bits_on_every_member_path(task_name, family) -> None:
    task = bench.task(task_name).replace(n_train=3, n_eval=2, steps=300)
    fam = bench.family(task, family)
    runs = [
        tune(fam, task, 3 * 6 * 2, method="cma", seed=5, population=6, threads=t, progress=False)
        for t in (1, 2)
    ]
    np.testing.assert_array_equal(runs[1].candidates, runs[0].candidates)
    np.testing.assert_array_equal(runs[1].costs.view(np.uint64), runs[0].costs.view(np.uint64))
    # Not a vacuous comparison: the candidates' costs differ from one another.
    assert len(np.unique(runs[0].costs)) == runs[0].costs.size


def test_the_evaluation_set_is_never_touched_while_tuning(monkeypatch) -> None:
    task = small_link(n_train=2, steps=300)
    fam = bench.family(task, "pd")
    ref = tune(fam, task, 16, method="cma", seed=3, population=4, progress=False)
    # A perturbed evaluation set (other size, other plants) gives the same tuning result...
    perturbed = task.replace(n_eval=3)
    assert len(perturbed.plants("eval")) == 3
    again = tune(fam, perturbed, 16, method="cma", seed=3, population=4, progress=False)
    np.testing.assert_array_equal(again.candidates, ref.candidates)
    np.testing.assert_array_equal(again.costs, ref.costs)
    # ... and asking for it while tuning would fail.
    original = Task.plants

    def spy(self, split):
        assert split == "train", "the tuner asked for the evaluation set"
        return original(self, split)

    monkeypatch.setattr(Task, "plants", spy)
    spied = tune(
        fam, task.replace(seed=task.seed), 16, method="cma", seed=3, population=4, progress=False
    )
    np.testing.assert_array_equal(spied.best, ref.best)


def test_training_and_evaluation_sets_are_disjoint_and_seeded() -> None:
    task = small_link(n_train=16, n_eval=32)
    train, ev = task.plants("train"), task.plants("eval")
    pairs_train = set(zip(train.params["tip_mass"], train.params["theta0"], strict=True))
    pairs_eval = set(zip(ev.params["tip_mass"], ev.params["theta0"], strict=True))
    assert not pairs_train & pairs_eval
    again = bench.task("flexible_rest_to_rest").replace(n_train=16, n_eval=32).plants("train")
    np.testing.assert_array_equal(again.x0, train.x0)
    np.testing.assert_array_equal(again.params["tip_mass"], train.params["tip_mass"])
    with pytest.raises(ValueError, match="split = 'test' is invalid"):
        task.plants("test")


def test_a_stopped_run_resumes_to_the_same_result(tmp_path, monkeypatch) -> None:
    task = small_link(n_train=2, steps=300)
    fam = bench.family(task, "pd")
    full = tune(fam, task, 24, method="cma", seed=1, population=4, progress=False)
    path = tmp_path / "run.npz"
    tune(fam, task, 24, method="cma", seed=1, population=4, progress=False, checkpoint=path)
    # Keep only the first generation, as if the run had stopped there.
    with np.load(path) as data:
        kept = {k: data[k] for k in ("header", "p0", "c0")}
    np.savez(path, n=np.array(1), **kept)
    calls = []
    original = Task.run

    def counting(self, controllers, split, **kw):
        calls.append(split)
        return original(self, controllers, split, **kw)

    monkeypatch.setattr(Task, "run", counting)
    resumed = tune(
        fam, task, 24, method="cma", seed=1, population=4, progress=False, checkpoint=path
    )
    assert calls == ["train"] * 2  # generations 2 and 3 only
    np.testing.assert_array_equal(resumed.candidates, full.candidates)
    np.testing.assert_array_equal(resumed.best, full.best)
    with pytest.raises(ParameterError, match="checkpoint .* is of another run"):
        tune(fam, task, 24, method="cma", seed=2, population=4, progress=False, checkpoint=path)


def test_bad_input_is_refused() -> None:
    task = small_link(n_train=2, steps=50)
    fam = bench.family(task, "pd")
    with pytest.raises(
        ParameterError,
        match=r"bounds\[1\] = \(2.0, 1.0\) is invalid: expected "
        "lower <= upper",
    ):
        Family("x", [0.0, 1.5], [0.0, 2.0], [1.0, 1.0], lambda p: C.ZeroInput())
    with pytest.raises(ParameterError, match=r"start\[0\] = 5.0 is invalid"):
        Family("x", [5.0], [0.0], [1.0], lambda p: C.ZeroInput())
    with pytest.raises(ParameterError, match=r"upper\[0\] = inf is invalid"):
        Family("x", [0.0], [0.0], [np.inf], lambda p: C.ZeroInput())
    with pytest.raises(ParameterError, match="budget = 0 is invalid"):
        tune(fam, task, 0, progress=False)
    with pytest.raises(
        ParameterError, match="budget = 3 is invalid: expected at least one generation"
    ):
        tune(fam, task, 3, method="cma", progress=False)
    with pytest.raises(ParameterError, match="method = 'bfgs' is invalid"):
        tune(fam, task, 100, method="bfgs", progress=False)
    with pytest.raises(ParameterError, match="population = 3 is invalid"):
        tune(fam, task, 100, method="de", population=3, progress=False)
    with pytest.raises(ValueError, match="controller family 'lqr' is not defined"):
        bench.family(task, "lqr")
    with pytest.raises(ValueError, match="task = 'nope' is unknown"):
        bench.task("nope")


@pytest.mark.parametrize("method", ["cma", "de", "random"])
def test_the_start_is_evaluated_so_tuning_never_returns_worse(method) -> None:
    task = small_link(n_train=2, steps=300)
    fam = bench.family(task, "pd")
    res = tune(fam, task, 2 * 5 * 2, method=method, seed=0, population=5, progress=False)
    np.testing.assert_array_equal(res.candidates[0], fam.start)
    start_cost = task.run(fam.build(fam.start), "train").cost.mean()
    assert res.costs[0] == start_cost
    assert res.best_cost <= start_cost


def test_a_start_on_the_bounds_is_evaluated_exactly() -> None:
    # The fuzzy family's start has consequents on their bounds (+-u_max).
    task = bench.task("acrobot_balance").replace(n_train=2, steps=100)
    fam = bench.family(task, "fuzzy")
    assert np.any((fam.start == fam.lower) | (fam.start == fam.upper))
    res = tune(fam, task, 2 * 2 * 2, method="cma", seed=0, population=2, progress=False)
    np.testing.assert_array_equal(res.candidates[0], fam.start)
    assert res.costs[0] == task.run(fam.build(fam.start), "train").cost.mean()
