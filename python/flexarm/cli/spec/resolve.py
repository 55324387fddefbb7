"""Resolution of a validated spec into flexarm objects (`resolve`, `load`, `Resolved`)."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

import flexarm as fa

from ...results import extra_state_count
from .controllers import CONTROLLERS, BuildContext
from .fields import SpecError, read_spec, unknown_key
from .models import MODELS
from .references import reference_state, resolve_state
from .sections import validate


# -------------------------------------------------------------------------------------------
# Resolution
# -------------------------------------------------------------------------------------------
def resolve_target(spec: Mapping[str, Any], model: fa.Model) -> np.ndarray:
    """The reference state: `[reference] state`; default the controller's `equilibrium`,
    else the upright."""
    ctrl = spec.get("controller") or {}
    if spec.get("reference") is not None:
        return reference_state(spec["reference"], model)
    if ctrl.get("equilibrium") is not None:
        return resolve_state(model, ctrl["equilibrium"], "controller.equilibrium")
    return resolve_state(model, "upright", "reference.state")


def build_model(kind: str, preset: str | None, params: Mapping[str, Any], key: str) -> fa.Model:
    entry = MODELS[kind]
    try:
        if preset is None:
            return entry.build(**params)
        return entry.presets[preset](**params)
    except SpecError:
        raise  # already names its key (a SpecError is a ValueError too)
    except (ValueError, TypeError) as exc:
        raise SpecError(key, f"invalid model: {exc}") from exc


def model_from_resolved(resolved: Mapping[str, Any]) -> fa.Model:
    """Rebuilds the nominal model from the metadata's `model` entry."""
    return MODELS[resolved["kind"]].build(**resolved["params"])


@dataclasses.dataclass
class Resolved:
    """A spec turned into flexarm objects: everything `fa.rollout` needs, plus what the
    metrics and the metadata need."""

    spec: dict[str, Any]
    model: fa.Model  # nominal
    models: list[fa.Model] | None  # per rollout (sweeps), else None
    controller: fa.controllers.Controller
    passive: bool
    target: np.ndarray
    x0: np.ndarray  # (N, nx)
    sweep_values: np.ndarray | None  # (N,) the swept parameter per rollout
    rollout_kwargs: dict[str, Any]
    metadata: dict[str, Any]

    @property
    def n(self) -> int:
        return int(self.x0.shape[0])

    def models_for(self, lo: int, hi: int) -> fa.Model | list[fa.Model]:
        return self.model if self.models is None else self.models[lo:hi]


def _initial_states(model: fa.Model, init: dict[str, Any], target: np.ndarray) -> np.ndarray:
    nx = model.nx
    kind = init["kind"]
    if kind == "list":
        rows = init["states"]
        for j, row in enumerate(rows):
            if len(row) != nx:
                raise SpecError(
                    f"initial.states[{j}]", f"expected a state of {nx} numbers, got {len(row)}"
                )
        return np.asarray(rows, dtype=np.float64)
    center = target if init["center"] is None else resolve_state(
        model, init["center"], "initial.center"
    )  # fmt: skip
    if kind == "grid":
        names = model.state_names()
        axes = []
        for name, axis in init["axes"].items():
            if name not in names:
                raise unknown_key(f"initial.axes.{name}", name, names)
            lo, hi = axis["offset"]
            axes.append((names.index(name), np.linspace(lo, hi, axis["n"])))
        axes.sort(key=lambda a: a[0])
        rows = []
        for combo in itertools.product(*(values for _, values in axes)):
            x = center.copy()
            for (index, _), offset in zip(axes, combo, strict=True):
                x[index] += offset
            rows.append(x)
        return np.asarray(rows)
    width_key = "half_width" if kind == "uniform" else "std"
    width = np.asarray(init[width_key])
    if width.shape != (nx,):
        raise SpecError(
            f"initial.{width_key}", f"expected a list of {nx} numbers, got {width.shape[0]}"
        )
    rng = np.random.default_rng(init["seed"])
    n = init["n"]
    if kind == "uniform":
        return center + rng.uniform(-1.0, 1.0, (n, nx)) * width
    return center + rng.standard_normal((n, nx)) * width


def _planned_rollouts(spec: Mapping[str, Any]) -> int:
    """The number of rollouts the spec asks for, from its counts alone (before any array is
    made), so that a spec of 10**15 rollouts is refused at once."""
    init = spec["initial"]
    if init["kind"] == "list":
        n = len(init["states"])
    elif init["kind"] == "grid":
        n = 1
        for axis in init["axes"].values():
            n *= int(axis["n"])
    else:
        n = int(init["n"])
    sweep = spec["sweep"]
    if sweep is not None and sweep["combine"] != "zip":
        n *= len(sweep["values"]) if sweep["kind"] == "values" else int(sweep["n"])
    return n


def check_size(spec: Mapping[str, Any], model: fa.Model) -> None:
    """`SpecError` if the run's recorded arrays (rollouts x records x (state, input and
    recorded outputs)) cannot fit in the memory the process may take (the limit `fa.rollout`
    applies: free memory, `RLIMIT_AS`/`RLIMIT_DATA`, the cgroup limit)."""
    from flexarm.rollout import available_memory

    sim = spec["simulation"]
    n = _planned_rollouts(spec)
    records = sim["steps"] // sim["record_every"] + 1 if sim["record_every"] else 1
    # States, inputs, the tip position and the energy recorded for the metrics, x0.
    width = model.nx + model.nu + 4
    needed = n * (records * width + model.nx) * 8
    available = available_memory()
    if available is not None and needed > available:
        raise SpecError(
            "initial" if spec["sweep"] is None else "sweep",
            f"{n} rollouts x {records} records x {width} values need {needed / 2**30:.3g} GiB "
            f"but only {available / 2**30:.3g} GiB is available: use fewer rollouts, a larger "
            "simulation.record_every, or split the run",
        )


def _sweep_values(sweep: dict[str, Any]) -> np.ndarray:
    kind = sweep["kind"]
    if kind == "values":
        return np.asarray(sweep["values"], dtype=np.float64)
    if kind == "linspace":
        return np.linspace(sweep["start"], sweep["stop"], sweep["n"])
    rng = np.random.default_rng(sweep["seed"])
    if kind == "uniform":
        return rng.uniform(sweep["low"], sweep["high"], sweep["n"])
    return sweep["mean"] + sweep["std"] * rng.standard_normal(sweep["n"])


def spec_digest(spec: Mapping[str, Any]) -> str:
    """SHA-256 of the validated spec (canonical JSON): identifies a run for --resume. The
    `[execution]` section is left out: it says where the run happens, not what it computes."""
    what = {k: v for k, v in spec.items() if k != "execution"}
    text = json.dumps(what, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def versions() -> dict[str, str]:
    import platform
    from importlib import metadata

    # The installed version, read without importing python-control (a second of start-up).
    out = {"flexarm": fa.__version__, "numpy": np.__version__,
           "control": metadata.version("control"), "python": platform.python_version()}  # fmt: skip
    try:
        out["pyarrow"] = metadata.version("pyarrow")
    except metadata.PackageNotFoundError:  # pragma: no cover
        pass
    return out


def resolve(spec: dict[str, Any]) -> Resolved:
    """Builds every object the run needs; raises `SpecError` naming the offending key."""
    m = spec["model"]
    entry = MODELS[m["kind"]]
    model = build_model(m["kind"], m["preset"], m["params"], "model")
    resolved_params = entry.resolved(model)

    target = resolve_target(spec, model)
    ctrl_cfg = dict(spec["controller"])

    centry = CONTROLLERS[ctrl_cfg["kind"]]
    ctx = BuildContext(model=model, target=target, key="controller", reference=spec["reference"])
    controller, ctrl_resolved = centry.build(ctx, ctrl_cfg)

    check_size(spec, model)
    x0 = _initial_states(model, spec["initial"], target)

    models: list[fa.Model] | None = None
    sweep_values: np.ndarray | None = None
    sweep = spec["sweep"]
    if sweep is not None:
        values = _sweep_values(sweep)
        param = sweep["parameter"]
        field = entry.params[param]
        per_value = []
        for j, v in enumerate(values):
            try:
                field.check(float(v), f"sweep.{param}")
            except SpecError as exc:
                raise SpecError(
                    "sweep", f"value {j} of {param} ({v:.6g}) is out of range: {exc.message}"
                ) from exc
            per_value.append(entry.build(**{**resolved_params, param: float(v)}))
        n0, nv = x0.shape[0], len(values)
        if sweep["combine"] == "zip":
            if nv != n0:
                raise SpecError(
                    "sweep.combine", f"zip needs as many values ({nv}) as initial states ({n0})"
                )
            models, sweep_values = per_value, values
        else:  # product: parameter value outer, initial state inner
            models = [mm for mm in per_value for _ in range(n0)]
            sweep_values = np.repeat(values, n0)
            x0 = np.tile(x0, (nv, 1))
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    if not np.isfinite(x0).all():
        raise SpecError("initial", "the initial states are not all finite")

    sim = spec["simulation"]
    keys = ("dt", "steps", "integrator", "record_every", "control_every", "rtol", "atol")
    rollout_kwargs = {k: sim[k] for k in (*keys, "state_bound")}
    metadata = {
        "spec": spec,
        "spec_sha256": spec_digest(spec),
        "model": {
            "kind": m["kind"],
            "preset": m["preset"],
            "params": resolved_params,
            "geometry": entry.geometry(resolved_params),
            "state_names": model.state_names(),
            "nq": model.nq,
            "nu": model.nu,
            "n_joints": model.n_joints,
            **extra_state_count(model.native),
        },  # fmt: skip
        "controller": ctrl_resolved,
        "passive": centry.passive,
        "target": target.tolist(),
        "sweep": None if sweep is None else {"parameter": sweep["parameter"]},
        "rollout": rollout_kwargs,
        "seeds": _seeds(spec),
        "n_rollouts": int(x0.shape[0]),
        "versions": versions(),
    }
    return Resolved(
        spec=spec, model=model, models=models, controller=controller, passive=centry.passive,
        target=target, x0=x0, sweep_values=sweep_values, rollout_kwargs=rollout_kwargs,
        metadata=metadata,
    )  # fmt: skip


def _seeds(spec: Mapping[str, Any]) -> dict[str, int]:
    out = {}
    for section in ("initial", "sweep"):
        sec = spec.get(section)
        if sec and sec.get("seed") is not None:
            out[section] = sec["seed"]
    return out


def load(path: str | Path) -> Resolved:
    """Reads, validates and resolves a spec file."""
    return resolve(validate(read_spec(path)))
