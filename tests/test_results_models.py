"""`res.save` / `fa.load` for every model kind: the file carries the model's schema
parameters and `fa.load` rebuilds the Python model (class, parameters, dynamics bit for bit),
and the inputs are named after the joint they act on (the Rust schema's `input_names`), in the
metadata and in the overview plot."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm._io import load_npz
from flexarm.cli import plots
from flexarm.results import input_labels


def _chain() -> fa.PlanarChain:
    rigid = fa.Link.rigid(mass=1.0, length=0.5)
    flexible = fa.Link.flexible(length=0.6, linear_density=1.0, flexural_rigidity=20.0, modes=2)
    return fa.PlanarChain([rigid, flexible.passive(), rigid.with_payload(0.2)])


def _joint_arm() -> fa.FlexibleJointArm:
    link = fa.Link.rigid(mass=1.0, length=0.5)
    joint = fa.ElasticJoint(motor_inertia=0.02, stiffness=50.0, damping=0.1)
    return fa.FlexibleJointArm([link, link], [joint, joint], gravity=(0.0, -9.81))


# (model, the input names expected from the schema and the actuated joints)
MODELS = {
    "acrobot": (fa.Acrobot.seed, ["elbow torque"]),
    "pendubot": (fa.Pendubot.spong1995, ["shoulder torque"]),
    "two_link": (lambda: fa.TwoLinkArm(actuated=(True, True)),
                 ["shoulder torque", "elbow torque"]),
    "flexible_link": (fa.FlexibleLink.classic, ["hub torque"]),
    "planar_chain": (_chain, ["joint 1 torque", "joint 3 torque"]),
    "flexible_joint_arm": (_joint_arm, ["motor 1 torque", "motor 2 torque"]),
}  # fmt: skip


@pytest.mark.parametrize("kind", list(MODELS))
def test_load_rebuilds_the_python_model_of_every_kind(kind, tmp_path):
    make, names = MODELS[kind]
    model = make()
    assert model.kind == kind
    rng = np.random.default_rng(1)
    x0 = 0.01 * rng.normal(size=(2, model.nx))
    res = fa.rollout(model, fa.controllers.ZeroInput(), x0, dt=1e-3, steps=10)
    assert res.ok.all(), res.status
    back = fa.load(res.save(tmp_path / f"{kind}.npz"))
    assert type(back.model) is type(model)
    assert back.model.parameters() == model.parameters()
    # The same model: dynamics and names bit for bit at a random state and input (small
    # enough that the stiffened flexible link's mass matrix is positive definite there).
    x, u = 0.01 * rng.normal(size=model.nx), rng.normal(size=model.nu)
    assert np.array_equal(back.model.forward_dynamics(x, u), model.forward_dynamics(x, u))
    assert back.model.state_names() == model.state_names()
    assert np.array_equal(back.x, res.x)
    # The inputs' names: from the schema, in the file, and on the overview's input panel.
    assert input_labels(model) == names
    arrays, meta = load_npz(tmp_path / f"{kind}.npz")
    assert meta["model"]["input_names"] == names


def test_schema_carries_input_names_for_every_kind():
    for kind in ("two_link", "acrobot", "pendubot", "flexible_link", "planar_chain",
                 "flexible_joint_arm"):  # fmt: skip
        names = fa._flexpy.schema(kind)["input_names"]
        assert names and all(isinstance(n, str) and n for n in names), kind


def test_overview_labels_inputs_by_name(tmp_path, monkeypatch):
    model = fa.TwoLinkArm(actuated=(True, True))
    x0 = np.tile(model.upright(), (3, 1)) + [[0.01, 0, 0, 0], [0, 0.01, 0, 0], [0, 0, 0.01, 0]]
    ctrl = fa.controllers.StateFeedback.lqr(model, model.upright(), np.eye(4), np.eye(2))
    path = fa.rollout(model, ctrl, x0, dt=0.01, steps=50).save(tmp_path / "arm.npz")
    arrays, meta = load_npz(path)
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, p, dpi=100: figures.append(fig) or p)
    plots.overview(arrays, meta, tmp_path / "o.png")
    labels = {ln.get_label() for ln in figures[0].axes[2].lines}
    assert {"shoulder torque", "elbow torque"} <= labels
    assert not any(label.startswith("input ") for label in labels)
    # A file without names in its metadata (older files, `flexarm rollout`): rebuilt from
    # the model.
    del meta["model"]["input_names"]
    plots.overview(arrays, meta, tmp_path / "o2.png")
    rebuilt = {ln.get_label() for ln in figures[1].axes[2].lines}
    assert {"shoulder torque", "elbow torque"} <= rebuilt


def test_signal_names_follow_the_joint_the_input_acts_on():
    # python-control signal names (issue 18): the Acrobot's only input is the elbow torque.
    expected = {"acrobot": ["tau2"], "pendubot": ["tau1"], "two_link": ["tau1", "tau2"],
                "flexible_link": ["tau1"], "planar_chain": ["tau1", "tau3"],
                "flexible_joint_arm": ["tau1", "tau2"]}  # fmt: skip
    for kind, (make, _) in MODELS.items():
        model = make()
        assert model.input_names() == expected[kind], kind
    acro = fa.Acrobot.seed()
    assert fa.linearize(acro, acro.upright(), outputs=["joint:0"]).input_labels == ["tau2"]
