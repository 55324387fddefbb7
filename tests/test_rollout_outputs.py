"""Outputs recorded by the engine (`fa.rollout(..., outputs=[...])`): `y` equals the model's
outputs evaluated afterwards on the recorded states, bit for bit, for every model and output
kind, every thread count, the SIMD lane path and the lockstep (Python callback) path, with NaN
after a failure as in `x`."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import perturbed

import flexarm as fa

NAMES = ["joint", "tip_position", "tip_angle", "reflected_tip", "point:0.5", "energy"]


def _models() -> dict[str, fa.Model]:
    return {
        "acrobot": fa.Acrobot.seed(),
        "flexible_link": fa.FlexibleLink(
            length=1.0, linear_density=1.0, flexural_rigidity=20.0, modes=2, tip_mass=0.1
        ),
        "chain": fa.PlanarChain(
            [fa.Link.flexible(1.0, 1.0, 20.0, modes=2), fa.Link.rigid(0.5, 0.8)],
            actuated=[True, False],
        ),
        "flexible_joint": fa.FlexibleJointArm.single_link(
            1.0, 1.0, motor_inertia=0.1, stiffness=50.0
        ),
    }


MODELS = _models()


def _names(model: fa.Model) -> list[str]:
    """Every whole output the model has, one component of each, and the energy."""
    have = []
    for name in NAMES:
        try:
            n = model.output(np.zeros(model.nx), name).shape[0] if name != "energy" else 2
        except ValueError:
            continue
        have += [name, f"{name}:{n - 1}"]
    return have


def _expected(model: fa.Model, x: np.ndarray, names: list[str]) -> np.ndarray:
    """`(ny,)` outputs at `x`, one call per name (the per-state path the engine replaces)."""
    parts = []
    for name in names:
        base, index = fa._flexpy.split_output(name)
        if base == "energy":
            e = np.array(model.energy(x))
            parts.append(e if index is None else e[index : index + 1])
        else:
            parts.append(model.output(x, name))
    return np.concatenate(parts)


def _check(model: fa.Model, res: fa.RolloutResult, names: list[str]) -> None:
    n, t, _ = res.x.shape
    assert res.y.shape == (n, t, len(res.output_names))
    assert res.y.dtype == np.float64 and res.y.flags.c_contiguous
    for i in range(n):
        for k in range(t):
            if np.isnan(res.x[i, k]).any():
                assert np.isnan(res.y[i, k]).all()
            else:
                want = _expected(model, res.x[i, k], names)
                assert res.y[i, k].tobytes() == want.tobytes(), (i, k)


def _x0(model: fa.Model, n: int) -> np.ndarray:
    x = np.zeros(model.nx)
    x[0] = 0.3
    return perturbed(x, n, 0.2, 0.1, seed=1)


@pytest.mark.parametrize("kind", list(MODELS))
@pytest.mark.parametrize("threads", [1, 2])
def test_y_equals_the_outputs_of_the_recorded_states(kind: str, threads: int) -> None:
    model = MODELS[kind]
    names = _names(model)
    gain = np.full((model.nu, model.nx), 0.5)
    ctrl = fa.controllers.StateFeedback(gain, x_ref=np.zeros(model.nx))
    res = fa.rollout(model, ctrl, _x0(model, 6), dt=1e-3, steps=40, record_every=4,
                     threads=threads, outputs=names)  # fmt: skip
    _check(model, res, names)
    energy = ["kinetic_energy", "potential_energy"]
    labels = []
    for name in names:
        base, index = fa._flexpy.split_output(name)
        if base == "energy":
            labels += energy if index is None else [energy[index]]
        else:
            labels += model.output_names(name)
    assert list(res.output_names) == labels


def test_labels_follow_model_output_names() -> None:
    model = MODELS["chain"]
    res = fa.rollout(model, fa.controllers.ZeroInput(), np.zeros(model.nx), dt=1e-3, steps=2,
                     outputs=["tip_position", "tip_angle:1", "energy", "energy:1"])  # fmt: skip
    assert res.output_names == (
        "tip_x", "tip_y", "tip_angle[1]", "kinetic_energy", "potential_energy", "potential_energy"
    )  # fmt: skip
    assert fa._flexpy.output_labels(model.native, ["joint"]) == model.output_names("joint")


def test_simd_lane_path_and_per_rollout_models(seed_acrobot, seed_lqr) -> None:
    # Plain state feedback on the two-link arm with RK4 runs four rollouts per SIMD vector;
    # 7 rollouts leave a padded last group. Per-rollout models vary the lengths (tip position).
    x_up = seed_acrobot.upright()
    x0 = perturbed(x_up, 7, 0.05, 0.1, seed=0)
    ctrl = fa.controllers.StateFeedback(seed_lqr, x_ref=x_up)
    models = [fa.Acrobot.seed().replace(l2=1.0 + 0.1 * i) for i in range(7)]
    names = ["tip_position", "joint:1", "energy"]
    for threads in (1, 2):
        res = fa.rollout(models, ctrl, x0, dt=0.002, steps=50, record_every=5,
                         threads=threads, outputs=names)  # fmt: skip
        for i, m in enumerate(models):
            _check(m, _sub(res, i), names)


def _sub(res: fa.RolloutResult, i: int) -> fa.RolloutResult:
    import dataclasses

    return dataclasses.replace(res, x=res.x[i : i + 1], y=res.y[i : i + 1])


def test_lockstep_callback_path_records_the_same_outputs(seed_acrobot, seed_lqr) -> None:
    x_up = seed_acrobot.upright()
    x0 = perturbed(x_up, 5, 0.05, 0.1, seed=2)
    ctrl = fa.controllers.StateFeedback(seed_lqr, x_ref=x_up)
    kw = dict(dt=0.002, steps=30, record_every=3, outputs=["tip_angle", "energy:0"])
    native = fa.rollout(seed_acrobot, ctrl, x0, integrator="dopri5", **kw)
    callback = fa.rollout(seed_acrobot, lambda t, x: -(x - x_up) @ seed_lqr.T, x0,
                          integrator="dopri5", threads=2, **kw)  # fmt: skip
    _check(seed_acrobot, callback, ["tip_angle", "energy:0"])
    assert native.y.shape == callback.y.shape


def test_failed_rollouts_have_nan_outputs_after_the_failure(seed_acrobot) -> None:
    # A huge gain diverges some rollouts; their outputs are NaN exactly where `x` is.
    x0 = perturbed(seed_acrobot.upright(), 8, 0.5, 0.5, seed=3)
    ctrl = fa.controllers.StateFeedback(np.full((1, 4), 1e4), x_ref=seed_acrobot.upright())
    for integrator in ("rk4", "euler"):
        res = fa.rollout(seed_acrobot, ctrl, x0, dt=0.01, steps=200, state_bound=50.0,
                         integrator=integrator, outputs=["tip_position", "energy"])  # fmt: skip
        assert (res.status != "ok").any()
        np.testing.assert_array_equal(np.isnan(res.y).any(axis=2), np.isnan(res.x).any(axis=2))
        _check(seed_acrobot, res, ["tip_position", "energy"])


def test_summary_mode_and_no_outputs(seed_acrobot) -> None:
    x0 = np.zeros((3, 4))
    res = fa.rollout(seed_acrobot, fa.controllers.ZeroInput(), x0, dt=0.01, steps=5,
                     record_every=0, outputs=["energy"])  # fmt: skip
    assert res.y.shape == (3, 0, 2) and res.x.shape == (3, 0, 4)
    res = fa.rollout(seed_acrobot, fa.controllers.ZeroInput(), x0, dt=0.01, steps=5)
    assert res.y.shape == (3, 6, 0) and res.output_names == ()


@pytest.mark.parametrize(
    ("outputs", "match"),
    [
        (["tip"], r"outputs\[0\] = \"tip\" is invalid"),
        (["joint", "joint:2"], r"outputs\[1\] = \"joint:2\" is invalid: expected a component"),
        (["point:3"], r"outputs\[0\] = \"point:3\" is invalid"),
        (["joint:x"], r"outputs\[0\] = \"joint:x\""),
    ],
)
def test_bad_output_names_name_the_entry(seed_acrobot, outputs, match) -> None:
    with pytest.raises(ValueError, match=match):
        fa.rollout(seed_acrobot, fa.controllers.ZeroInput(), np.zeros(4), dt=0.01, steps=2,
                   outputs=outputs)  # fmt: skip


def test_split_output_matches_the_python_parser() -> None:
    from flexarm.models import split_output

    for name in ["joint", "joint:1", "tip_position:0", "point:0.5", "point:-0.5:1", "tip_angle"]:
        assert fa._flexpy.split_output(name) == split_output(name)
    for bad in ["tip", "joint:", "joint:1:2", "point"]:
        with pytest.raises(ValueError):
            fa._flexpy.split_output(bad)
        with pytest.raises(ValueError):
            split_output(bad)
    with pytest.raises(TypeError):
        fa._flexpy.split_output(3)
