"""The `[reference]` section: a target state and a joint reference."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

import flexarm as fa

from .fields import Field, SpecError, choice, number, number_list, number_or_list, state, table

# -------------------------------------------------------------------------------------------
# References: the [reference] section as a target state and a joint reference
# -------------------------------------------------------------------------------------------
_SHAPER = {
    "kind": choice(("zv", "zvd"), required=True, doc="zero vibration (derivative) shaper"),
    "omega_n": number(gt=0, required=True, doc="the mode to cancel (rad/s)"),
    "zeta": number(ge=0, le=0.99, default=0.0, doc="its damping ratio"),
}
REFERENCE_KINDS: dict[str, dict[str, Field]] = {
    "setpoint": {"state": state(required=True, doc="the set point (a state)")},
    "step": {
        "before": number_list(required=True, doc="joint angles before the step (rad)"),
        "after": number_list(required=True, doc="joint angles from t_step on (rad)"),
        "t_step": number(ge=0, default=0.0, doc="time of the step (s)"),
    },
    "quintic": {
        "q0": number_list(required=True, doc="start joint angles (rad)"),
        "q1": number_list(required=True, doc="end joint angles (rad)"),
        "duration": number(gt=0, required=True, doc="move time (s)"),
        "t0": number(ge=0, default=0.0, doc="start of the move (s)"),
    },
    "sinusoid": {
        "amplitude": number_list(required=True, doc="per joint (rad)"),
        "omega": number_or_list(required=True, doc="angular frequency (rad/s)"),
        "offset": number_list(doc="centre per joint (rad), default 0"),
        "phase": number_list(doc="phase per joint (rad), default 0"),
    },
}
REFERENCE_COMMON = {
    "shaper": table(_SHAPER, doc="input shaper applied to the joint reference"),
}
_JOINT_LISTS = {"step": ("before", "after"), "quintic": ("q0", "q1"),
                "sinusoid": ("amplitude", "offset", "phase")}  # fmt: skip


def _reference_joints(ref: Mapping[str, Any], model: fa.Model) -> dict[str, Any]:
    """The joint reference of a non-setpoint [reference], lengths checked against the model
    (one value per joint, `n_joints`): a JSON-able dict, `reference_from_resolved`'s input."""
    nj = model.n_joints
    out: dict[str, Any] = {"kind": ref["kind"]}
    for name in REFERENCE_KINDS[ref["kind"]]:
        value = ref[name]
        if name in _JOINT_LISTS.get(ref["kind"], ()) or (
            name == "omega" and isinstance(value, list)
        ):
            if value is not None and len(value) != nj:
                raise SpecError(
                    f"reference.{name}",
                    f"expected a list of {nj} numbers (one per joint), got {len(value)}",
                )
        out[name] = value
    return out


def reference_state(ref: Mapping[str, Any], model: fa.Model) -> np.ndarray:
    """The state a [reference] settles at, the target of the metrics: the set point, or the
    final joint angles of a time-varying reference (step: `after`; quintic: `q1`; sinusoid:
    its `offset`, the centre of the oscillation) with zero modal coordinates and velocities."""
    if ref["kind"] == "setpoint":
        return resolve_state(model, ref["state"], "reference.state")
    joints = _reference_joints(ref, model)
    final = {"step": "after", "quintic": "q1", "sinusoid": "offset"}[ref["kind"]]
    x = np.zeros(model.nx)
    if joints[final] is not None:
        x[: model.n_joints] = joints[final]
    return x


def reference_from_resolved(resolved: Mapping[str, Any]) -> fa.references.Reference:
    """A `fa.references.Reference` from a resolved reference dict (`kind`, its values for
    the selected joints, `shaper`)."""
    R = fa.references
    kind = resolved["kind"]
    if kind == "setpoint":
        ref = R.setpoint(resolved["q"])
    elif kind == "step":
        ref = R.step(resolved["before"], resolved["after"], resolved["t_step"])
    elif kind == "quintic":
        ref = R.quintic(resolved["q0"], resolved["q1"], resolved["duration"], resolved["t0"])
    else:
        ref = R.sinusoid(resolved["amplitude"], resolved["omega"], resolved["offset"],
                         resolved["phase"])  # fmt: skip
    shaper = resolved.get("shaper")
    if shaper is not None:
        make = fa.controllers.ZVShaper if shaper["kind"] == "zv" else fa.controllers.ZVDShaper
        ref = ref.shaped(make(shaper["omega_n"], shaper["zeta"]))
    return ref


def resolve_state(model: fa.Model, value: str | list[float], key: str) -> np.ndarray:
    """A `state` field as an `(nx,)` array for `model`."""
    if isinstance(value, str):
        fn = getattr(model, value, None)
        if fn is None:
            raise SpecError(key, f"this model has no named state {value!r}")
        return np.asarray(fn(), dtype=np.float64)
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (model.nx,):
        raise SpecError(key, f"expected a state of {model.nx} numbers, got {arr.shape[0]}")
    return arr
