"""One set of defaults: the Python signatures, the presets and the CLI agree with the Rust
schema (`flexcore::schema`), and every model rebuilt from `parameters()` is bit-identical."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import flexarm as fa
from flexarm import _flexpy
from flexarm.models import schema_defaults


def norm(v: Any) -> Any:
    """Lists and tuples alike, arrays as nested tuples (for comparing defaults)."""
    if isinstance(v, np.ndarray):
        return norm(v.tolist())
    if isinstance(v, list | tuple):
        return tuple(norm(x) for x in v)
    if isinstance(v, dict):
        return {k: norm(x) for k, x in v.items()}
    return v


def sub_schema(kind: str, name: str) -> dict[str, Any]:
    (param,) = [p for p in _flexpy.schema(kind)["params"] if p["name"] == name]
    return param["schema"]


def rust_defaults(schema: dict[str, Any]) -> dict[str, Any]:
    """`{name: default}`, with `inspect.Parameter.empty` for required parameters."""
    return {
        p["name"]: inspect.Parameter.empty if p["required"] else norm(p["default"])
        for p in schema["params"]
    }


def dataclass_defaults(cls: type) -> dict[str, Any]:
    return {
        f.name: inspect.Parameter.empty if f.default is dataclasses.MISSING else norm(f.default)
        for f in dataclasses.fields(cls)
    }


def signature_defaults(fn: Callable[..., Any], names: list[str]) -> dict[str, Any]:
    params = inspect.signature(fn).parameters
    return {n: norm(params[n].default) for n in names}


def test_every_kind_has_a_schema() -> None:
    kinds = _flexpy.model_kinds()
    assert kinds == [
        "two_link",
        "acrobot",
        "pendubot",
        "flexible_link",
        "planar_chain",
        "flexible_joint_arm",
    ]
    for kind in kinds:
        s = _flexpy.schema(kind)
        assert s["kind"] == kind
        for p in s["params"]:
            assert p["doc"], (kind, p["name"])
            assert p["required"] or p["default"] is not None or p["default_doc"], p


@pytest.mark.parametrize(
    ("kind", "cls"),
    [
        ("two_link", fa.TwoLinkParams),
        ("flexible_link", fa.FlexibleLinkParams),
    ],
)
def test_dataclass_fields_are_the_rust_schema(kind: str, cls: type) -> None:
    # Same names, same order (positional arguments), same defaults.
    rust = rust_defaults(_flexpy.schema(kind))
    assert dataclass_defaults(cls) == rust
    assert list(dataclass_defaults(cls)) == list(rust)


def test_fixed_actuation_classes_match_their_kind() -> None:
    for cls in (fa.Acrobot, fa.Pendubot):
        rust = rust_defaults(_flexpy.schema(cls._KIND))
        assert norm(cls._ACTUATED) == rust["actuated"]
        assert {k: v for k, v in rust.items() if k != "actuated"} == {
            k: v for k, v in rust_defaults(_flexpy.schema("two_link")).items() if k != "actuated"
        }
        assert cls().kind == cls._KIND
    assert fa.TwoLinkArm().kind == "two_link"


def test_link_and_joint_signatures_are_the_rust_sub_schemas() -> None:
    link = rust_defaults(sub_schema("planar_chain", "links"))
    assert dataclass_defaults(fa.Link) == link
    assert sub_schema("flexible_joint_arm", "links") == sub_schema("planar_chain", "links")
    assert signature_defaults(fa.Link.flexible, ["modes"]) == {"modes": link["modes"]}
    joint = rust_defaults(sub_schema("flexible_joint_arm", "joints"))
    assert dataclass_defaults(fa.ElasticJoint) == joint
    assert signature_defaults(fa.FlexibleJointArm.single_link, ["damping", "motor_friction"]) == {
        "damping": joint["damping"],
        "motor_friction": joint["motor_friction"],
    }


@pytest.mark.parametrize(
    ("kind", "fn"),
    [
        ("planar_chain", fa.PlanarChain.__init__),
        ("flexible_joint_arm", fa.FlexibleJointArm.__init__),
        ("flexible_joint_arm", fa.FlexibleJointArm.single_link),
    ],
)
def test_gravity_defaults_are_the_rust_schema(kind: str, fn: Callable[..., Any]) -> None:
    assert signature_defaults(fn, ["gravity"]) == {"gravity": schema_defaults(kind)["gravity"]}


def cli_defaults_or_skip(kind: str) -> dict[str, Any]:
    """The hook for the command line: `flexarm.cli.spec` (or its package) may expose
    `cli_defaults(kind) -> {name: default}`; then it must agree with Rust too."""
    try:
        spec = importlib.import_module("flexarm.cli.spec")
    except ImportError:
        pytest.skip("no flexarm.cli.spec")
    hook = getattr(spec, "cli_defaults", None)
    if hook is None:
        pytest.skip("flexarm.cli.spec does not expose cli_defaults(kind) yet")
    return hook(kind)


@pytest.mark.parametrize("kind", _flexpy.model_kinds())
def test_cli_defaults_are_the_rust_schema(kind: str) -> None:
    cli = cli_defaults_or_skip(kind)
    rust = rust_defaults(_flexpy.schema(kind))
    for name, value in cli.items():
        assert name in rust, f"{kind}: the CLI has {name!r}, Rust does not"
        if rust[name] is not inspect.Parameter.empty and rust[name] is not None:
            assert norm(value) == rust[name], (kind, name)


# ---------------------------------------------------------------------------------------------
# Presets and rebuilding from parameters().


@pytest.mark.parametrize(
    ("cls", "name"),
    [
        (cls, name)
        for cls in (fa.TwoLinkArm, fa.Acrobot, fa.Pendubot)
        for name in ("seed", "spong1995", "gymnasium")
    ],
)
def test_two_link_presets_are_the_rust_presets(cls: type, name: str) -> None:
    model = getattr(cls, name)()
    assert norm(model.parameters()) == norm(_flexpy.preset(cls._KIND, name))
    assert name in _flexpy.schema(cls._KIND)["presets"]


def test_flexible_link_classic_is_the_rust_preset() -> None:
    classic = _flexpy.preset("flexible_link", "classic")
    assert norm(fa.FlexibleLink.classic().parameters()) == norm(classic)
    assert classic["flexural_rigidity"] == 10.0 and classic["modes"] == 3
    assert classic["gravity"] == [0.0, 0.0]


def example_models() -> list[fa.Model]:
    link = fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, damping_ratio=0.02)
    return [
        fa.TwoLinkArm(m1=1.3, l2=0.8, gravity=(0.3, -9.0), actuated=(True, True)),
        fa.Acrobot.seed(),
        fa.Pendubot.spong1995(b1=0.1),
        fa.FlexibleLink.classic(),
        link,
        # Without hub inertia the stiffened linear model's mass matrix is indefinite at the
        # test's random deflections (docs/large_deflection.md): the linear model here.
        fa.FlexibleLink(
            1.0,
            1.0,
            10.0,
            gravity=9.81,
            boundary="clamped_free",
            modes=2,
            centrifugal_stiffening=False,
        ),
        fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, second_order=True),
        fa.FlexibleLink.from_modal(link.modal_parts(), hub_inertia=0.2, damping_ratio=0.05),
        fa.PlanarChain(
            [
                fa.Link.flexible(1.0, 1.0, 10.0, modes=2, tip_mass=0.2, damping_ratio=0.01),
                fa.Link.rigid(1.0, 0.5).passive(),
                fa.Link.from_modal(link.modal_parts(), joint_inertia=0.05),
            ]
        ),
        fa.FlexibleJointArm.single_link(1.0, 1.0, motor_inertia=0.1, stiffness=50.0),
    ]


@pytest.mark.parametrize("index", range(len(example_models())))
def test_rebuilt_from_parameters_is_bit_identical(index: int) -> None:
    model = example_models()[index]
    rebuilt = _flexpy.build_model(model.kind, model.parameters())
    assert rebuilt.kind == model.kind
    rng = np.random.default_rng(index)
    for _ in range(5):
        q = rng.uniform(-0.5, 0.5, model.nq)
        qd = rng.uniform(-0.5, 0.5, model.nq)
        assert np.array_equal(rebuilt.mass_matrix(q), model.native.mass_matrix(q))
        assert np.array_equal(rebuilt.bias(q, qd), model.native.bias(q, qd))
    x0 = rng.uniform(-0.1, 0.1, model.nx)
    ctrl = fa.controllers.ZeroInput()
    a = fa.rollout(model, ctrl, x0, dt=1e-3, steps=50)
    b = fa.rollout(model.replace(), ctrl, x0, dt=1e-3, steps=50)
    assert np.array_equal(a.x, b.x)
    # parameters() is complete: resolving it again changes nothing.
    assert norm(rebuilt.parameters()) == norm(model.parameters())


def test_actuated_joints() -> None:
    assert fa.Acrobot().actuated_joints() == [1]
    assert fa.Pendubot().actuated_joints() == [0]
    assert fa.FlexibleLink.classic().actuated_joints() == [0]
    chain = fa.PlanarChain([fa.Link.rigid(1, 1).passive(), fa.Link.rigid(1, 1)])
    assert chain.actuated_joints() == [1]
    arm = fa.FlexibleJointArm([fa.Link.rigid(1, 1)] * 2, [fa.ElasticJoint(0.1, 50.0)] * 2)
    assert arm.actuated_joints() == [0, 1]


def test_unknown_and_nested_errors_come_from_rust() -> None:
    with pytest.raises(ValueError, match=r"^ml = 1\.0 is invalid: .*did you mean 'm1'\?"):
        _flexpy.build_model("two_link", {"ml": 1.0})
    with pytest.raises(ValueError, match=r"^links\[1\]\.length = -1 is invalid"):
        _flexpy.build_model(
            "planar_chain",
            {"links": [{"mass": 1.0, "length": 1.0}, {"mass": 1.0, "length": -1.0}]},
        )
    with pytest.raises(ValueError, match=r"^kind = \"nope\" is invalid"):
        _flexpy.schema("nope")
    with pytest.raises(ValueError, match=r"preset = \"nope\" is invalid: expected a preset"):
        _flexpy.preset("two_link", "nope")
