"""The `[model]` section: the registry of model kinds for specs (`MODELS`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import flexarm as fa

from .fields import Field, SpecError, _fail, _kinded, boolean, choice, integer, number, number_list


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


def _two_link_fields(with_actuation: bool) -> dict[str, Field]:
    f = {
        "m1": number(gt=0, doc="mass of link 1 (kg)"),
        "m2": number(gt=0, doc="mass of link 2 (kg)"),
        "l1": number(gt=0, doc="length of link 1 (m)"),
        "l2": number(gt=0, doc="length of link 2 (m)"),
        "lc1": number(ge=0, doc="joint 1 to centre of mass of link 1 (m)"),
        "lc2": number(ge=0, doc="joint 2 to centre of mass of link 2 (m)"),
        "I1": number(ge=0, doc="inertia of link 1 about its centre of mass (kg m^2)"),
        "I2": number(ge=0, doc="inertia of link 2 about its centre of mass (kg m^2)"),
        "b1": number(ge=0, doc="viscous friction at joint 1 (N m s/rad)"),
        "b2": number(ge=0, doc="viscous friction at joint 2 (N m s/rad)"),
        "gravity": number_list(length=2, doc="gravity vector (m/s^2)"),
    }
    if with_actuation:
        f["actuated"] = Field(_check_actuated, "a list of 2 booleans", doc="actuated joints")
    return f


def _check_actuated(value: Any, key: str) -> list[bool]:
    if not (
        isinstance(value, list) and len(value) == 2 and all(isinstance(v, bool) for v in value)
    ):
        raise _fail(key, "a list of 2 booleans", value)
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


def _two_link_entry(cls: type[fa.TwoLinkArm], with_actuation: bool, doc: str) -> ModelEntry:
    def build(**params: Any) -> fa.Model:
        return cls(**_tuple_params(params))

    def preset(name: str) -> Callable[..., fa.Model]:
        def make(**params: Any) -> fa.Model:
            return getattr(cls, name)(**_tuple_params(params))

        return make

    return ModelEntry(
        params=_two_link_fields(with_actuation),
        build=build,
        presets={name: preset(name) for name in ("seed", "spong1995", "gymnasium")},
        resolved=_two_link_resolved,
        geometry=_two_link_geometry,
        doc=doc,
    )


def _flexible_link_fields() -> dict[str, Field]:
    return {
        "length": number(gt=0, doc="link length (m)"),
        "linear_density": number(gt=0, doc="mass per length (kg/m)"),
        "flexural_rigidity": number(gt=0, doc="EI (N m^2)"),
        "hub_inertia": number(ge=0, doc="hub/motor inertia about the joint (kg m^2)"),
        "tip_mass": number(ge=0, doc="payload mass at the tip (kg)"),
        "tip_inertia": number(ge=0, doc="payload rotary inertia (kg m^2)"),
        "modes": integer(ge=0, doc="number of assumed modes"),
        "damping_ratio": number(ge=0, doc="modal damping ratio, every mode"),
        "gravity": number(ge=0, doc="gravity along -y (m/s^2); 0 for a horizontal arm"),
        "boundary": choice(("clamped_mass", "clamped_free"), doc="assumed-mode shapes"),
        "hub_friction": number(ge=0, doc="viscous friction at the hub (N m s/rad)"),
    }


# The flexible link of DESIGN.md's first cut: 1 m, 1 kg/m, EI = 10 N m^2, hub 0.1 kg m^2,
# payload 0.1 kg; three clamped-mass modes with 1 % damping, horizontal.
_FLEXIBLE_CLASSIC = dict(
    length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1, tip_mass=0.1,
    modes=3, damping_ratio=0.01,
)  # fmt: skip


def _flexible_link_resolved(model: fa.Model) -> dict[str, Any]:
    p = dataclasses.asdict(model.params)  # type: ignore[attr-defined]
    p.pop("modal", None)
    p.pop("centrifugal_stiffening", None)
    return p


def _flexible_link_geometry(params: Mapping[str, Any]) -> dict[str, Any]:
    """One flexible link: its mode shapes sampled along the beam for the deformed drawing."""
    model = fa.FlexibleLink(**params)
    return {"links": [_sampled_link(model.modal_parts(), params["length"], model.n_modes)]}


# --- planar_chain: links as an array of tables -------------------------------------------
_LINK_COMMON = {
    "joint_inertia": number(ge=0, default=0.0, doc="rotor inertia at the link's joint (kg m^2)"),
    "tip_mass": number(ge=0, default=0.0, doc="payload mass at the link's tip (kg)"),
    "tip_inertia": number(ge=0, default=0.0, doc="payload rotary inertia (kg m^2)"),
    "joint_friction": number(ge=0, default=0.0, doc="viscous friction at the joint (N m s/rad)"),
    "actuated": boolean(default=True, doc="the joint has a motor (one input)"),
}
LINK_KINDS: dict[str, dict[str, Field]] = {
    "rigid": {
        "mass": number(gt=0, required=True, doc="link mass (kg)"),
        "length": number(gt=0, required=True, doc="link length (m)"),
        "com": number(ge=0, doc="joint to centre of mass (m), default length / 2"),
        "inertia": number(ge=0, doc="inertia about the centre of mass, default m l^2 / 12"),
    },
    "flexible": {
        "length": number(gt=0, required=True, doc="link length (m)"),
        "linear_density": number(gt=0, required=True, doc="mass per length (kg/m)"),
        "flexural_rigidity": number(gt=0, required=True, doc="EI (N m^2)"),
        "modes": integer(ge=0, default=2, doc="number of assumed modes"),
        "boundary": choice(("clamped_free", "clamped_mass"), default="clamped_free"),
        "damping_ratio": number(ge=0, default=0.0, doc="modal damping ratio, every mode"),
    },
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


def _chain_build(**params: Any) -> fa.Model:
    if params.get("links") is None:
        raise SpecError("model.links", "missing required key (expected a non-empty array of "
                        "link tables, [[model.links]])")  # fmt: skip
    gravity = params.get("gravity")
    links = [_chain_link(link) for link in params["links"]]
    return fa.PlanarChain(links, gravity=(0.0, -9.81) if gravity is None else tuple(gravity))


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
    return {"links": links, "gravity": list(model.gravity)}  # type: ignore[attr-defined]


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


MODELS: dict[str, ModelEntry] = {
    "acrobot": _two_link_entry(fa.Acrobot, False, "rigid two-link arm actuated at the elbow"),
    "pendubot": _two_link_entry(fa.Pendubot, False, "rigid two-link arm actuated at the shoulder"),
    "two_link": _two_link_entry(fa.TwoLinkArm, True, "rigid two-link arm, any actuation"),
    "flexible_link": ModelEntry(
        params=_flexible_link_fields(),
        build=lambda **params: fa.FlexibleLink(**params),
        presets={"classic": lambda **params: fa.FlexibleLink(**{**_FLEXIBLE_CLASSIC, **params})},
        resolved=_flexible_link_resolved,
        geometry=_flexible_link_geometry,
        doc="one flexible link (Euler-Bernoulli, assumed modes) on an actuated hub",
    ),
    "planar_chain": ModelEntry(
        params={
            "links": Field(_check_links, "an array of link tables", doc="[[model.links]]"),
            "gravity": number_list(length=2, doc="gravity vector (m/s^2), default [0, -9.81]"),
        },
        build=_chain_build,
        presets={},
        resolved=_chain_resolved,
        geometry=_chain_geometry,
        doc="a planar chain of rigid and flexible links (assumed modes per link)",
    ),
}
