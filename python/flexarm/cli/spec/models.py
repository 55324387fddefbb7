"""The `[model]` section: the registry of model kinds for specs (`MODELS`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import flexarm as fa
from flexarm import _flexpy

from .fields import (
    Field,
    SpecError,
    _fail,
    _kinded,
    boolean,
    check_table,
    choice,
    integer,
    number,
    number_list,
    number_or_list,
    show,
    unknown_key,
)


# -------------------------------------------------------------------------------------------
# Registries
# -------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ModelEntry:
    """A model kind for specs.

    `params`: the accepted parameter keys. `presets`: named parameter sets, each a function
    `(**params) -> Model` (explicit parameters override the preset). `build(**params)` builds
    from explicit parameters only. `resolved(model) -> dict` gives every parameter explicitly,
    so that `build(**resolved(model))` rebuilds the same model (stored in the metadata).
    `geometry(params) -> dict` describes the links for drawing (see `plots.py`).
    """

    params: Mapping[str, Field]
    build: Callable[..., fa.Model]
    presets: Mapping[str, Callable[..., fa.Model]]
    resolved: Callable[[fa.Model], dict[str, Any]]
    geometry: Callable[[Mapping[str, Any]], dict[str, Any]]
    doc: str = ""


def _bound_kwargs(bounds: str) -> dict[str, float]:
    """The schema's bound (`"> 0"`, `">= 0"`, `"finite"`, ...) as `number(...)` keywords
    (a whole number stays an `int`, so messages read `> 0` as the schema writes it)."""
    for prefix, key in ((">= ", "ge"), ("> ", "gt")):
        if bounds.startswith(prefix):
            value = float(bounds[len(prefix) :])
            return {key: int(value) if value.is_integer() else value}
    return {}


def _field(param: Mapping[str, Any], fill_default: bool) -> Field:
    """The spec field of one Rust schema parameter (type, bound, doc and unit from Rust).

    `fill_default`: whether validation fills in the Rust default. Top-level model keys do not
    (an absent key leaves the model, or the preset, its own value); link tables do."""
    doc = param["doc"] + (f" ({param['unit']})" if param["unit"] else "")
    if param["default_doc"]:
        doc += f"; default {param['default_doc']}"
    elif param["default"] is not None:
        doc += f"; default {show(param['default'])}"
    kw: dict[str, Any] = {"doc": doc, "model_default": param["default"]}
    if param["required"]:
        kw["required"] = True
    elif fill_default:
        kw["default"] = param["default"]
    kind = param["type"]
    if kind == "real":
        return number(**_bound_kwargs(param["bounds"]), **kw)
    if kind == "integer":
        return integer(ge=int(_bound_kwargs(param["bounds"]).get("ge", 0)), **kw)
    if kind == "bool":
        return boolean(**kw)
    if kind == "choice":
        return choice(tuple(param["choices"]), **kw)
    if kind == "vector2":
        return number_list(length=2, **kw)
    if kind == "real_or_list":
        return number_or_list(**kw)
    if kind == "bool_list":
        return Field(_check_booleans, "a list of booleans", **kw)
    raise ValueError(f"no spec field for schema type {kind!r} ({param['name']})")


def schema_fields(
    params: list[Mapping[str, Any]], skip: tuple[str, ...] = (), fill_default: bool = False
) -> dict[str, Field]:
    """Spec fields built from Rust schema parameters (`flexarm._flexpy.schema(kind)["params"]`),
    in schema order, without `skip`, nested tables, explicit modal arrays (not expressible in
    TOML) and parameters a model kind fixes (the Acrobot's actuation)."""
    return {
        p["name"]: _field(p, fill_default)
        for p in params
        if p["name"] not in skip and p["type"] not in ("tables", "modal") and p["bounds"] != "fixed"
    }


def _check_booleans(value: Any, key: str) -> list[bool]:
    if not (isinstance(value, list) and value and all(isinstance(v, bool) for v in value)):
        raise _fail(key, "a list of booleans", value)
    return list(value)


def _two_link_resolved(model: fa.Model) -> dict[str, Any]:
    p = model.params.resolved()  # type: ignore[attr-defined]
    p["gravity"] = list(p["gravity"])
    p["actuated"] = list(p["actuated"])
    return p


def _two_link_geometry(params: Mapping[str, Any]) -> dict[str, Any]:
    return {"links": [{"kind": "rigid", "length": params["l1"]},
                      {"kind": "rigid", "length": params["l2"]}]}  # fmt: skip


def _tuple_params(params: dict[str, Any]) -> dict[str, Any]:
    out = dict(params)
    for key in ("gravity", "actuated"):
        if key in out and out[key] is not None:
            out[key] = tuple(out[key])
    return out


def _two_link_entry(cls: type[fa.TwoLinkArm], doc: str) -> ModelEntry:
    def build(**params: Any) -> fa.Model:
        return cls(**_tuple_params(params))

    def preset(name: str) -> Callable[..., fa.Model]:
        def make(**params: Any) -> fa.Model:
            return getattr(cls, name)(**_tuple_params(params))

        return make

    return ModelEntry(
        params=schema_fields(_flexpy.schema(cls._KIND)["params"]),
        build=build,
        presets={name: preset(name) for name in _flexpy.schema(cls._KIND)["presets"]},
        resolved=_two_link_resolved,
        geometry=_two_link_geometry,
        doc=doc,
    )


def _flexible_link_resolved(model: fa.Model) -> dict[str, Any]:
    p = dataclasses.asdict(model.params)  # type: ignore[attr-defined]
    p.pop("modal", None)
    return p


def _flexible_link_geometry(params: Mapping[str, Any]) -> dict[str, Any]:
    """One flexible link: its mode shapes sampled along the beam for the deformed drawing."""
    model = fa.FlexibleLink(**params)
    return {"links": [_sampled_link(model.modal_parts(), params["length"], model.n_modes)]}


# --- planar_chain: links as an array of tables -------------------------------------------
def _link_params() -> list[Mapping[str, Any]]:
    chain = _flexpy.schema("planar_chain")["params"]
    return next(p for p in chain if p["name"] == "links")["schema"]["params"]


# Which of the link schema's parameters each `kind` of link table takes (the schema lists
# them flat, with `body` choosing; types, bounds, defaults and docs all come from Rust).
_LINK_GROUPS = {
    "rigid": ("mass", "length", "com", "inertia"),
    "flexible": ("length", "linear_density", "flexural_rigidity", "modes", "boundary",
                 "damping_ratio"),
}  # fmt: skip
_LINK_FIELDS = schema_fields(_link_params(), skip=("body",), fill_default=True)
_REQUIRED = {"rigid": ("mass", "length"), "flexible": ("length", "linear_density",
             "flexural_rigidity")}  # fmt: skip
LINK_KINDS: dict[str, dict[str, Field]] = {
    kind: {
        name: dataclasses.replace(_LINK_FIELDS[name], required=True, default=None)
        if name in _REQUIRED[kind]
        else _LINK_FIELDS[name]
        for name in names
    }
    for kind, names in _LINK_GROUPS.items()
}
_LINK_COMMON = {
    name: field
    for name, field in _LINK_FIELDS.items()
    if not any(name in names for names in _LINK_GROUPS.values())
}


def _check_links(value: Any, key: str) -> list[dict[str, Any]]:
    expected = 'a non-empty array of link tables ([[model.links]], kind = "rigid" | "flexible")'
    if not (isinstance(value, list) and value):
        raise _fail(key, expected, value)
    out = []
    for i, link in enumerate(value):
        k = f"{key}[{i}]"
        if not isinstance(link, dict):
            raise _fail(k, "a link table", link)
        out.append(_kinded(link, k, LINK_KINDS, common=_LINK_COMMON))
    return out


def _chain_link(link: Mapping[str, Any]) -> fa.Link:
    opts = {k: link[k] for k in _LINK_COMMON}
    if link["kind"] == "rigid":
        return fa.Link.rigid(link["mass"], link["length"], link["com"], link["inertia"], **opts)
    return fa.Link.flexible(
        link["length"], link["linear_density"], link["flexural_rigidity"], link["modes"],
        boundary=link["boundary"], damping_ratio=link["damping_ratio"], **opts,
    )  # fmt: skip


# The chain-level drive settings (`flexcore::model::joint_extras::model_params`).
_DRIVE_KEYS = ("friction_smoothing", "input_type", "input_delay")


def _drive(params: Mapping[str, Any]) -> dict[str, Any]:
    return {k: params[k] for k in _DRIVE_KEYS if params.get(k) is not None}


def _chain_build(**params: Any) -> fa.Model:
    if params.get("links") is None:
        raise SpecError("model.links", "missing required key (expected a non-empty array of "
                        "link tables, [[model.links]])")  # fmt: skip
    gravity = params.get("gravity")
    links = [_chain_link(link) for link in params["links"]]
    return fa.PlanarChain(
        links, gravity=(0.0, -9.81) if gravity is None else tuple(gravity), **_drive(params)
    )


def _chain_resolved(model: fa.Model) -> dict[str, Any]:
    links = []
    for link in model.links:  # type: ignore[attr-defined]
        common = {k: getattr(link, k) for k in _LINK_COMMON}
        if link.body == "rigid":
            links.append({"kind": "rigid", "mass": link.mass, "length": link.length,
                          "com": link.com, "inertia": link.inertia, **common})  # fmt: skip
        else:
            links.append({
                "kind": "flexible", "length": link.length, "linear_density": link.linear_density,
                "flexural_rigidity": link.flexural_rigidity, "modes": link.modes,
                "boundary": link.boundary, "damping_ratio": link.damping_ratio, **common,
            })  # fmt: skip
    return {
        "links": links,
        "gravity": list(model.gravity),  # type: ignore[attr-defined]
        **model.drive,  # type: ignore[attr-defined]
    }


def _sampled_link(parts: Mapping[str, Any], length: float, n_modes: int) -> dict[str, Any]:
    """A flexible link's drawing data: mode shapes sampled at about 32 stations."""
    every = max(1, parts["nodes"].size // 32)
    return {
        "kind": "flexible",
        "length": float(length),
        "modes": int(n_modes),
        "s": parts["nodes"][::every].tolist(),
        "phi": parts["node_values"][::every].tolist(),
        "tip_slope": np.asarray(parts["tip_slope"]).tolist(),
        "tip_deflection": np.asarray(parts["tip_deflection"]).tolist(),
    }


def _chain_geometry(params: Mapping[str, Any]) -> dict[str, Any]:
    """Per link: a rigid segment, or the flexible drawer's sampled mode shapes."""
    model = _chain_build(**params)
    links = []
    for i, link in enumerate(params["links"]):
        if link["kind"] == "rigid" or link["modes"] == 0:
            links.append({"kind": "rigid", "length": float(link["length"])})
        else:
            links.append(_sampled_link(model.modal_parts(i), link["length"], link["modes"]))
    return {"links": links}


# --- flexible_joint_arm: rigid links and elastic joints as arrays of tables ---------------
def _joint_params() -> list[Mapping[str, Any]]:
    arm = _flexpy.schema("flexible_joint_arm")["params"]
    return next(p for p in arm if p["name"] == "joints")["schema"]["params"]


_JOINT_FIELDS = schema_fields(_joint_params(), fill_default=True)


def _check_rigid_links(value: Any, key: str) -> list[dict[str, Any]]:
    links = _check_links(value, key)
    for i, link in enumerate(links):
        if link["kind"] != "rigid":
            raise SpecError(f"{key}[{i}].kind", 'a flexible-joint arm has rigid links: expected '
                            f'"rigid", got {show(link["kind"])}')  # fmt: skip
    return links


def _check_joints(value: Any, key: str) -> list[dict[str, Any]]:
    expected = "a non-empty array of elastic-joint tables ([[model.joints]])"
    if not (isinstance(value, list) and value):
        raise _fail(key, expected, value)
    out = []
    for i, joint in enumerate(value):
        k = f"{key}[{i}]"
        if not isinstance(joint, dict):
            raise _fail(k, "an elastic-joint table", joint)
        for name in joint:
            if name not in _JOINT_FIELDS:
                raise unknown_key(f"{k}.{name}", name, _JOINT_FIELDS)
        out.append(check_table(joint, _JOINT_FIELDS, k))
    return out


def _fja_build(**params: Any) -> fa.Model:
    for name in ("links", "joints"):
        if params.get(name) is None:
            raise SpecError(f"model.{name}", f"missing required key (expected a non-empty array "
                            f"of tables, [[model.{name}]])")  # fmt: skip
    gravity = params.get("gravity")
    links = [_chain_link(link) for link in params["links"]]
    joints = [fa.ElasticJoint(**{k: j[k] for k in _JOINT_FIELDS}) for j in params["joints"]]
    return fa.FlexibleJointArm(
        links, joints, gravity=(0.0, -9.81) if gravity is None else tuple(gravity),
        **_drive(params),
    )  # fmt: skip


def _fja_resolved(model: fa.Model) -> dict[str, Any]:
    chain = _chain_resolved(model)
    joints = [dataclasses.asdict(j) for j in model.joints]  # type: ignore[attr-defined]
    drive = model.drive  # type: ignore[attr-defined]
    return {"links": chain["links"], "joints": joints, "gravity": chain["gravity"], **drive}


def _fja_geometry(params: Mapping[str, Any]) -> dict[str, Any]:
    return {"links": [{"kind": "rigid", "length": float(link["length"])}
                      for link in params["links"]]}  # fmt: skip


MODELS: dict[str, ModelEntry] = {
    "acrobot": _two_link_entry(fa.Acrobot, "rigid two-link arm actuated at the elbow"),
    "pendubot": _two_link_entry(fa.Pendubot, "rigid two-link arm actuated at the shoulder"),
    "two_link": _two_link_entry(fa.TwoLinkArm, "rigid two-link arm, any actuation"),
    "flexible_link": ModelEntry(
        params=schema_fields(_flexpy.schema("flexible_link")["params"]),
        build=lambda **params: fa.FlexibleLink(**params),
        presets={"classic": lambda **params: fa.FlexibleLink.classic(**params)},
        resolved=_flexible_link_resolved,
        geometry=_flexible_link_geometry,
        doc="one flexible link (Euler-Bernoulli, assumed modes) on an actuated hub",
    ),
    "planar_chain": ModelEntry(
        params={
            "links": Field(_check_links, "an array of link tables", doc="[[model.links]]"),
            **schema_fields(_flexpy.schema("planar_chain")["params"]),
        },
        build=_chain_build,
        presets={},
        resolved=_chain_resolved,
        geometry=_chain_geometry,
        doc="a planar chain of rigid and flexible links (assumed modes per link)",
    ),
    "flexible_joint_arm": ModelEntry(
        params={
            "links": Field(
                _check_rigid_links,
                "an array of rigid link tables",
                doc='[[model.links]], kind = "rigid"',
            ),
            "joints": Field(
                _check_joints,
                "an array of elastic-joint tables",
                doc="[[model.joints]]: motor_inertia, stiffness, damping, "
                "motor_friction (one per link)",
            ),
            **schema_fields(_flexpy.schema("flexible_joint_arm")["params"]),
        },  # fmt: skip
        build=_fja_build,
        presets={},
        resolved=_fja_resolved,
        geometry=_fja_geometry,
        doc="Spong's (1987) flexible-joint arm: rigid links driven through elastic joints",
    ),
}


def cli_defaults(kind: str) -> dict[str, Any]:
    """`{key: default}` of the `[model]` keys of `kind` as a spec applies them: the value
    validation fills in, else the model's own default (both from the Rust schema; the test
    `tests/test_schema.py` checks them against it). Empty for a model kind that specs do not
    offer."""
    if kind not in MODELS:
        return {}
    fields = MODELS[kind].params
    return {
        name: field.default if field.default is not None else field.model_default
        for name, field in fields.items()
        if name not in ("links", "joints")
    }
