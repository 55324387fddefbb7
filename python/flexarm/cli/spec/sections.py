"""Section schemas and the validation of a whole spec document (`validate`)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from flexarm.rollout import INTEGRATORS

from .controllers import CONTROLLERS
from .fields import (
    Field,
    SpecError,
    _fail,
    _kinded,
    check_table,
    choice,
    integer,
    is_number,
    join,
    kept_rollouts,
    number,
    number_list,
    state,
    string,
    string_list,
    unknown_key,
)
from .models import MODELS, ModelEntry
from .references import REFERENCE_COMMON, REFERENCE_KINDS

# -------------------------------------------------------------------------------------------
# Section schemas (kind-dependent sections list their fields per kind)
# -------------------------------------------------------------------------------------------
SIMULATION_FIELDS = {
    "integrator": choice(INTEGRATORS, default="rk4"),
    "dt": number(gt=0, required=True, doc="sample interval (s)"),
    "steps": integer(ge=1, doc="number of sample intervals"),
    "duration": number(gt=0, doc="simulated time (s); steps = round(duration / dt)"),
    "record_every": integer(ge=1, default=1, doc="record every k-th sample"),
    "control_every": integer(ge=1, default=1, doc="controller period in samples"),
    "rtol": number(gt=0, default=1e-8, doc="dopri5 relative tolerance"),
    "atol": number(gt=0, default=1e-10, doc="dopri5 absolute tolerance"),
    "state_bound": number(gt=0, default=1e6, doc="a rollout stops as diverged beyond this"),
}
_CENTER = state(doc="centre of the distribution/grid (default: the reference)")
INITIAL_KINDS: dict[str, dict[str, Field]] = {
    "list": {
        "states": Field(lambda v, k: _check_states(v, k), "a list of states", required=True)
    },  # fmt: skip
    "grid": {
        "center": _CENTER,
        "axes": Field(
            lambda v, k: _check_axes(v, k),
            "a table",
            required=True,
            doc="state name -> {offset = [lo, hi], n = count}",
        ),
    },  # fmt: skip
    "uniform": {
        "center": _CENTER,
        "half_width": number_list(ge=0, required=True, doc="per-state half widths"),
        "n": integer(ge=1, required=True),
        "seed": integer(ge=0, required=True),
    },
    "normal": {
        "center": _CENTER,
        "std": number_list(ge=0, required=True, doc="per-state standard deviations"),
        "n": integer(ge=1, required=True),
        "seed": integer(ge=0, required=True),
    },
}
SWEEP_KINDS: dict[str, dict[str, Field]] = {
    "values": {"values": number_list(required=True)},
    "linspace": {
        "start": number(required=True),
        "stop": number(required=True),
        "n": integer(ge=1, required=True),
    },
    "uniform": {
        "low": number(required=True),
        "high": number(required=True),
        "n": integer(ge=1, required=True),
        "seed": integer(ge=0, required=True),
    },
    "normal": {
        "mean": number(required=True),
        "std": number(ge=0, required=True),
        "n": integer(ge=1, required=True),
        "seed": integer(ge=0, required=True),
    },
}
SWEEP_COMMON = {
    "parameter": string(required=True, doc="a numeric model parameter"),
    "combine": choice(("product", "zip"), default="product"),
}
METRICS_FIELDS = {
    "angle_tol": number(gt=0, default=0.05, doc="success: |wrapped joint-angle error| (rad)"),
    "velocity_tol": number(gt=0, default=0.1, doc="success: |joint-velocity error| (rad/s)"),
    "settle_band": number(gt=0, default=0.02, doc="settling band on the angle error (rad)"),
    "tip_window": number(gt=0, le=1, default=0.2, doc="final fraction for tip vibration"),
    "tip_deflection_tol": number(
        gt=0,
        default=0.005,
        doc="success, flexible models: final |tip deflection w(L)| of every flexible link (m)",
    ),
    "tip_rate_tol": number(
        gt=0, default=0.05, doc="success, flexible models: final |dw(L)/dt| (m/s)"
    ),
}
OUTPUT_FIELDS = {
    "path": string(doc="results file (.npz); the metrics table goes next to it (.parquet)"),
    "format": choice(("npz", "dataset"), default="npz",
                     doc="npz: one OUT.metrics.parquet; dataset: a Parquet dataset folder "
                         "OUT.metrics/ with one file per chunk"),
    "chunk": integer(ge=1, default=1024, doc="rollouts per part file (for --resume)"),
    "keep_trajectories": kept_rollouts(
        doc="trajectories kept in OUT.npz: a count (the first k rollouts) or a list of "
            "rollout indices; every rollout where omitted"),
}  # fmt: skip
# How the batch runs; never what it computes (the results are the same on every backend, so
# the section is left out of the run's digest and --resume works across backends).
EXECUTION_FIELDS = {
    "backend": choice(("local", "dask"), default="local",
                      doc="local: threads in Rust; dask: one task per chunk on a Dask cluster"),
    "scheduler": string(doc="a running Dask scheduler's address, e.g. \"tcp://host:8786\""),
    "local_workers": integer(ge=1, doc="start a LocalCluster of this many worker processes"),
    "chunk": integer(ge=1, doc="rollouts per task and part file (default: output.chunk)"),
    "retries": integer(ge=0, default=2, doc="re-runs of a chunk task that raised"),
    "connect_timeout": number(gt=0, default=10.0, doc="give up reaching the scheduler (s)"),
}  # fmt: skip
ANALYSIS_FIELDS = {
    "equilibrium": state(doc="linearization point (default: the reference)"),
    "outputs": string_list(default=["joint:0"], doc="outputs for the transmission zeros"),
}
TOP_LEVEL = ("description", "model", "reference", "controller", "simulation", "initial",
             "sweep", "metrics", "output", "analysis", "execution")  # fmt: skip
REQUIRED_SECTIONS = ("model", "controller", "simulation", "initial")


def _check_states(value: Any, key: str) -> list[list[float]]:
    expected = "a non-empty list of states (lists of numbers)"
    if not (isinstance(value, list) and value):
        raise _fail(key, expected, value)
    out = []
    for i, row in enumerate(value):
        ok = isinstance(row, list) and row and all(is_number(v) and math.isfinite(v) for v in row)
        if not ok:
            raise _fail(f"{key}[{i}]", "a list of numbers", row)
        out.append([float(v) for v in row])
    return out


_AXIS = {"offset": number_list(length=2, required=True), "n": integer(ge=1, required=True)}


def _check_axes(value: Any, key: str) -> dict[str, dict[str, Any]]:
    if not isinstance(value, dict) or not value:
        raise _fail(key, "a non-empty table of axes: name = {offset = [lo, hi], n = count}", value)
    out = {}
    for name, axis in value.items():
        if not isinstance(axis, dict):
            raise _fail(join(key, name), "a table {offset = [lo, hi], n = count}", axis)
        out[name] = check_table(axis, _AXIS, join(key, name))
    return out


def _section(
    raw: Mapping[str, Any], name: str, required: tuple[str, ...] = REQUIRED_SECTIONS
) -> dict[str, Any] | None:
    if name not in raw:
        if name in required:
            raise SpecError(name, f"missing required section [{name}]")
        return None
    value = raw[name]
    if not isinstance(value, dict):
        raise _fail(name, f"a table [{name}]", value)
    return value


# -------------------------------------------------------------------------------------------
# Validation
# -------------------------------------------------------------------------------------------
def validate(
    raw: Mapping[str, Any], required: tuple[str, ...] = REQUIRED_SECTIONS
) -> dict[str, Any]:
    """Checks the whole document against the schema and fills in defaults (no model needed).
    `required`: the sections that must be present (`flexarm analyze` needs only [model]);
    an absent optional section is `None` (or its defaults, for metrics/output/analysis)."""
    for key in raw:
        if key not in TOP_LEVEL:
            raise unknown_key(key, key, list(TOP_LEVEL))
    spec: dict[str, Any] = {}
    if "description" in raw:
        spec["description"] = string().check(raw["description"], "description")

    # [model]
    m = _section(raw, "model", ("model",))
    assert m is not None
    kind_key, preset_key = "model.kind", "model.preset"
    presets = [f"{k}.{p}" for k, e in MODELS.items() for p in e.presets]
    kind = choice(tuple(MODELS)).check(m["kind"], kind_key) if "kind" in m else None
    preset = None
    if "preset" in m:
        given = m["preset"]
        if kind is not None and isinstance(given, str) and "." not in given:
            given = f"{kind}.{given}"  # kind = "acrobot", preset = "seed"
        preset = choice(tuple(presets)).check(given, preset_key)
        preset_kind, preset = preset.split(".", 1)
        if kind is not None and kind != preset_kind:
            raise SpecError(
                preset_key,
                f"preset {m['preset']!r} is for the {preset_kind} model, but kind = {kind!r}",
            )
        kind = preset_kind
    if kind is None:
        raise SpecError(
            "model", "missing required key 'preset' (e.g. \"acrobot.seed\") or 'kind' "
            f"(one of {', '.join(MODELS)})",
        )  # fmt: skip
    entry = MODELS[kind]
    params = {}
    for key, value in m.items():
        if key in ("kind", "preset"):
            continue
        if key not in entry.params:
            raise unknown_key(join("model", key), key, ["kind", "preset", *entry.params])
        params[key] = entry.params[key].check(value, join("model", key))
    spec["model"] = {"kind": kind, "preset": preset, "params": params}

    # [reference]
    r = _section(raw, "reference")
    spec["reference"] = (
        None
        if r is None
        else _kinded(r, "reference", REFERENCE_KINDS, common=REFERENCE_COMMON, default="setpoint")
    )

    # [controller]
    c = _section(raw, "controller", required)
    kinds = {k: e.fields for k, e in CONTROLLERS.items()}
    spec["controller"] = None if c is None else _kinded(c, "controller", kinds)

    # [simulation]
    s = _section(raw, "simulation", required)
    spec["simulation"] = None if s is None else _simulation(s)

    # [initial]
    i = _section(raw, "initial", required)
    spec["initial"] = None if i is None else _kinded(i, "initial", INITIAL_KINDS)

    # [sweep]
    w = _section(raw, "sweep", required)
    spec["sweep"] = None if w is None else _sweep(w, entry, kind)

    for name, fields in (("metrics", METRICS_FIELDS), ("output", OUTPUT_FIELDS),
                         ("analysis", ANALYSIS_FIELDS)):  # fmt: skip
        sec = _section(raw, name, required)
        spec[name] = check_table(sec or {}, fields, name)
    spec["execution"] = _execution(_section(raw, "execution", required) or {}, raw, spec)
    return spec


def _execution(e: Mapping[str, Any], raw: Mapping[str, Any], spec: dict[str, Any]) -> dict:
    ex = check_table(e, EXECUTION_FIELDS, "execution")
    if ex["scheduler"] is not None and ex["local_workers"] is not None:
        raise SpecError(
            "execution.local_workers",
            "give either 'scheduler' (a running cluster) or 'local_workers' (a LocalCluster "
            "started for the run), not both",
        )
    output = spec["output"]
    if ex["chunk"] is None:
        ex["chunk"] = output["chunk"]
    elif "chunk" in (raw.get("output") or {}) and output["chunk"] != ex["chunk"]:
        raise SpecError(
            "execution.chunk",
            f"{ex['chunk']} differs from output.chunk = {output['chunk']} (a task writes one "
            "part file): give one of them",
        )
    output["chunk"] = ex["chunk"]
    return ex


def _simulation(s: Mapping[str, Any]) -> dict[str, Any]:
    sim = check_table(s, SIMULATION_FIELDS, "simulation")
    if (sim["steps"] is None) == (sim["duration"] is None):
        raise SpecError("simulation", "give exactly one of 'steps' or 'duration'")
    if sim["steps"] is None:
        ratio = sim["duration"] / sim["dt"]
        if not ratio < 2.0**62:  # also inf and nan: round() would raise OverflowError
            raise SpecError(
                "simulation.duration",
                f"duration / dt = {ratio:.3g} steps is far too many (duration = "
                f"{sim['duration']} s, dt = {sim['dt']} s)",
            )
        steps = round(ratio)
        if steps < 1 or abs(steps * sim["dt"] - sim["duration"]) > 1e-9 * max(1.0, sim["duration"]):
            raise SpecError(
                "simulation.duration",
                f"expected a whole number of dt = {sim['dt']} s, got {sim['duration']}",
            )
        sim["steps"] = steps
    if sim["steps"] % sim["record_every"]:
        raise SpecError(
            "simulation.record_every",
            f"expected a divisor of steps = {sim['steps']}, got {sim['record_every']}",
        )
    return sim


def _sweep(w: Mapping[str, Any], entry: ModelEntry, kind: str) -> dict[str, Any]:
    sweep = _kinded(w, "sweep", SWEEP_KINDS, common=SWEEP_COMMON, default="values")
    numeric = [k for k, f in entry.params.items() if f.expected.startswith("a number")]
    if sweep["parameter"] not in numeric:
        raise SpecError(
            "sweep.parameter",
            f"expected a numeric parameter of the {kind} model ({', '.join(numeric)}), "
            f"got {json.dumps(sweep['parameter'])}",
        )
    if sweep["kind"] == "uniform" and not sweep["low"] < sweep["high"]:
        raise SpecError("sweep.high", f"expected a number > low = {sweep['low']}")
    return sweep
