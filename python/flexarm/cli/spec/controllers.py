"""The `[controller]` section: the registry of controller kinds for specs (`CONTROLLERS`)
and their builders.

The keys a spec gives a native controller (names, types, defaults, bounds, units and docs)
come from the Rust registry, `flexarm._flexpy.controller_schema(kind)` (`from_schema`); only
what the command line adds is written here: gain design (`lqr = {Q, R}` and its
`equilibrium`, `natural_frequency` / `damping_ratio`, the swing-up's catch `Q`, `R`,
`level`), torque limits through `Saturated`, and the spelling `wrap_angles`."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import flexarm as fa
from flexarm.controllers import (
    actuated_joints,
    equilibrium_residual,
    joint_inertia,
    pd_gains,
    select_joints,
)

from .fields import (
    Field,
    SpecError,
    boolean,
    join,
    matrix,
    number,
    number_list,
    number_or_list,
    state,
    table,
)
from .references import _reference_joints, reference_from_resolved, resolve_state


def from_schema(kind: str, name: str, *, spec_name: str | None = None, **overrides: Any) -> Field:
    """The spec field of parameter `name` of the registered controller `kind`, from its Rust
    schema: the type (`real` -> a number with the schema's bound, `per_input`/`gain` -> a
    number or one per input, `matrix`/`array` -> a matrix, `vector` -> a list of numbers,
    `flags`/`bool` -> booleans, `choice`), the default, the unit and the doc. `overrides` are
    the CLI's own (`required=False` where the command line computes the value, a `ge` bound
    it checks before building)."""
    from flexarm import _flexpy

    params = {p["name"]: p for p in _flexpy.controller_schema(kind)["params"]}
    p = params[name]
    unit = f" ({p['unit']})" if p["unit"] else ""
    kw: dict[str, Any] = {"doc": p["doc"] + unit}
    if p["required"] and p["default"] is None:
        kw["required"] = True
    elif p["default"] is not None:
        kw["default"] = p["default"]
    bound = p["bound"] or {}
    kind_ = p["type"]
    if kind_ == "real":
        if bound.get("min") is not None:
            low = float(bound["min"])  # a whole number prints as the schema writes it: `> 0`
            kw["gt" if bound.get("strict") else "ge"] = int(low) if low.is_integer() else low
        kw.update(overrides)
        return number(**kw)
    kw.update(overrides)
    if kind_ in ("per_input", "gain"):
        return number_or_list(**kw)
    if kind_ in ("matrix", "array"):
        kw.pop("ge", None)
        return matrix(**kw)
    if kind_ == "vector":
        return number_list(**kw)
    if kind_ in ("bool", "flags"):
        return boolean(**kw)
    raise ValueError(f"no spec field for {kind}.{name} of type {kind_!r}")  # pragma: no cover


@dataclasses.dataclass
class BuildContext:
    """What a controller builder may use: the nominal model, the reference state, and a
    helper that turns a `state` field into an `(nx,)` array (errors name `key`), and the
    validated [reference] section (`None` if absent)."""

    model: fa.Model
    target: np.ndarray
    key: str
    reference: Mapping[str, Any] | None = None

    def state(self, value: str | list[float], key: str) -> np.ndarray:
        return resolve_state(self.model, value, key)


@dataclasses.dataclass(frozen=True)
class ControllerEntry:
    """A controller kind for specs: accepted keys, and `build(ctx, cfg) -> (controller,
    resolved)` where `resolved` is a JSON-able dict (gains included) from which the
    controller can be rebuilt without the spec. `passive` controllers apply no input (energy
    drift is reported for them)."""

    fields: Mapping[str, Field]
    build: Callable[[BuildContext, dict[str, Any]], tuple[fa.controllers.Controller, dict]]
    passive: bool = False
    doc: str = ""


def _build_zero(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    return fa.controllers.ZeroInput(), {"kind": "zero"}


def _build_open_loop(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    u = np.asarray(cfg["u"], dtype=np.float64)
    nu = ctx.model.nu
    if u.ndim == 1:
        u = u[:, None]
    if u.shape[1] != nu:
        raise SpecError(
            join(ctx.key, "u"),
            f"expected {nu} input(s) per control period for this model, got {u.shape[1]}",
        )
    return fa.controllers.OpenLoop(u), {"kind": "open_loop", "u": u.tolist()}


def _as_square(value: Any, n: int, key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        if arr.shape != (n,):
            raise SpecError(key, f"expected a diagonal of {n} numbers, got {arr.shape[0]}")
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise SpecError(key, f"expected a {n}x{n} matrix, got {arr.shape[0]}x{arr.shape[1]}")
    return arr


def _lqr_weights(
    q_value: Any, r_value: Any, nx: int, nu: int, key: str
) -> tuple[np.ndarray, np.ndarray]:
    """`(Q (nx, nx), R (nu, nu))` from a spec's weights (diagonals or full matrices), refused
    here with the spec key (`<key>.Q` / `<key>.R`) unless `Q` is symmetric positive
    semidefinite and `R` symmetric positive definite (`flexarm.linear.check_weights`, the
    check `fa.lqr` makes; the fast path of `_lqr_gain` would otherwise solve the Riccati
    equation for an indefinite `Q` and return a gain that minimises nothing)."""
    from flexarm.linear import check_weights

    q = _as_square(q_value, nx, join(key, "Q"))
    r = _as_square(r_value, nu, join(key, "R"))
    try:
        check_weights(q, r)
    except ValueError as exc:
        message = str(exc)
        name = "R" if message.startswith("R ") else "Q"
        raise SpecError(join(key, name), message.split(" is invalid: ", 1)[-1]) from exc
    return q, r


def _bounds(value: Any, nu: int, key: str) -> Any:
    if isinstance(value, list) and len(value) != nu:
        raise SpecError(key, f"expected a number or a list of {nu} numbers, got {len(value)}")
    return value


def _per_input(value: Any, nu: int) -> Any:
    return value if value is None or isinstance(value, list) else [float(value)] * nu


def _build_state_feedback(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    _setpoint_only(ctx, "state_feedback")
    model = ctx.model
    nx, nu = model.nx, model.nu
    if (cfg["K"] is None) == (cfg["lqr"] is None):
        raise SpecError(
            ctx.key, "state_feedback needs exactly one of 'K' (a gain) or 'lqr' = {Q, R}"
        )
    resolved: dict[str, Any] = {"kind": "state_feedback"}
    if cfg["K"] is not None:
        k = np.atleast_2d(np.asarray(cfg["K"], dtype=np.float64))
        if k.shape != (nu, nx):
            raise SpecError(
                join(ctx.key, "K"), f"expected a {nu}x{nx} gain, got {k.shape[0]}x{k.shape[1]}"
            )
    else:
        eq_key = join(ctx.key, "equilibrium")
        x_eq = ctx.target if cfg["equilibrium"] is None else ctx.state(cfg["equilibrium"], eq_key)
        residual = equilibrium_residual(model, x_eq)
        if residual > 1e-9:
            raise SpecError(
                eq_key,
                f"the LQR point is not an equilibrium of the model (|xdot| = {residual:.3g})",
            )
        q, r = _lqr_weights(cfg["lqr"]["Q"], cfg["lqr"]["R"], nx, nu, join(ctx.key, "lqr"))
        try:
            k = _lqr_gain(model, x_eq, q, r)
        except Exception as exc:  # python-control raises several kinds
            raise SpecError(join(ctx.key, "lqr"), f"LQR design failed: {exc}") from exc
        resolved["lqr"] = {"Q": q.tolist(), "R": r.tolist(), "equilibrium": x_eq.tolist()}
    u_ff = cfg["u_ff"]
    if u_ff is not None and len(u_ff) != nu:
        raise SpecError(join(ctx.key, "u_ff"), f"expected a list of {nu} numbers, got {len(u_ff)}")
    u_max = _bounds(cfg["u_max"], nu, join(ctx.key, "u_max"))
    u_min = _bounds(cfg["u_min"], nu, join(ctx.key, "u_min"))
    # Scalars are broadcast here: `broadcast_bounds` reads a Python float as shape (1,), so a
    # scalar limit would be refused for nu > 1 (the metadata keeps the value as given).
    ctrl = fa.controllers.StateFeedback(
        k, x_ref=ctx.target, u_ff=u_ff, u_max=_per_input(u_max, nu), u_min=_per_input(u_min, nu),
        wrap_angles=cfg["wrap_angles"],
    )  # fmt: skip
    try:
        ctrl.build(model)
    except (ValueError, TypeError) as exc:
        raise SpecError(ctx.key, str(exc)) from exc
    resolved.update(
        K=k.tolist(), x_ref=ctx.target.tolist(), u_ff=u_ff, u_max=u_max, u_min=u_min,
        wrap_angles=cfg["wrap_angles"],
    )  # fmt: skip
    return ctrl, resolved


def _lqr_gain(model: fa.Model, x_eq: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """`fa.lqr(model, x_eq, q, r)` without importing python-control (a second or more of
    start-up: it loads scipy.signal, scipy.stats and matplotlib) when python-control would
    compute it with scipy anyway (no slycot installed): its own steps, `X =
    scipy.linalg.solve_continuous_are(A, B, Q, R)`, `K = solve(R, B^T X)`, so the gain is the
    same bit for bit (`tests/cli/test_examples.py` compares it with `fa.lqr`). Otherwise, or
    for weights python-control would refuse (not symmetric), `fa.lqr` itself."""
    import importlib.util

    symmetric = np.array_equal(q, q.T) and np.array_equal(r, r.T)
    if importlib.util.find_spec("slycot") is not None or not symmetric:
        return fa.lqr(model, x_eq, q, r)
    from scipy.linalg import solve_continuous_are

    a, b = model.linearization(model.check_state(x_eq, "x_eq"), None)
    a = np.array(a, ndmin=2, dtype=float)
    b = np.array(b, ndmin=2, dtype=float)
    q = np.array(q, ndmin=2, dtype=float)
    r = np.array(r, ndmin=2, dtype=float)
    x = solve_continuous_are(a, b, q, r)
    return np.asarray(np.linalg.solve(r, b.T @ x), dtype=np.float64)


def _joint_reference(ctx: BuildContext, joints: list[int]) -> tuple[Any, dict[str, Any]]:
    """The spec's reference over `joints` (a set point: the target's joint angles)."""
    ref = ctx.reference
    if ref is None or ref["kind"] == "setpoint":
        resolved: dict[str, Any] = {"kind": "setpoint", "q": [float(ctx.target[j]) for j in joints]}
        shaper = None if ref is None else ref["shaper"]
    else:
        values = _reference_joints(ref, ctx.model)
        resolved = {k: select_joints(v, joints) for k, v in values.items()}
        shaper = ref["shaper"]
    resolved["joints"] = joints
    resolved["shaper"] = shaper
    try:
        return reference_from_resolved(resolved), resolved
    except (ValueError, TypeError) as exc:
        raise SpecError("reference", f"invalid reference: {exc}") from exc


def _setpoint_only(ctx: BuildContext, kind: str) -> None:
    if ctx.reference is not None and ctx.reference["kind"] != "setpoint":
        raise SpecError(
            "reference.kind",
            f"controller kind = {json.dumps(kind)} regulates to a set point; expected "
            f'kind = "setpoint", got {json.dumps(ctx.reference["kind"])}',
        )


def _pd_gains(
    ctx: BuildContext, cfg: dict[str, Any], n: int, inertia: np.ndarray | None
) -> tuple[list[float], list[float], dict[str, Any]]:
    """`kp`, `kd` given, or computed from `natural_frequency` w (rad/s) and `damping_ratio`
    z: `kp = J w^2`, `kd = 2 z w J` with `J` the joint inertia (`inertia`, torque-level laws)
    or 1 (acceleration-level laws)."""
    given = cfg["kp"] is not None or cfg["kd"] is not None
    if given == (cfg["natural_frequency"] is not None):
        raise SpecError(ctx.key, "give either 'kp' and 'kd' or 'natural_frequency' (and "
                        "optionally 'damping_ratio') for the gains")  # fmt: skip
    if given:
        out = []
        for name in ("kp", "kd"):
            value = cfg[name]
            if value is None:
                raise SpecError(join(ctx.key, name), "missing required key (with the other gain)")
            value = _bounds(value, n, join(ctx.key, name))
            out.append([float(value)] * n if not isinstance(value, list) else value)
        return out[0], out[1], {}
    w = _bounds(cfg["natural_frequency"], n, join(ctx.key, "natural_frequency"))
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), (n,))
    kp, kd = pd_gains(w, cfg["damping_ratio"], n, inertia)
    return kp, kd, {"natural_frequency": w.tolist(), "damping_ratio": cfg["damping_ratio"]}


def _limited(ctrl: Any, cfg: dict[str, Any], ctx: BuildContext) -> Any:
    if cfg["u_max"] is None:
        return ctrl
    u_max = _bounds(cfg["u_max"], ctx.model.nu, join(ctx.key, "u_max"))
    return fa.controllers.Saturated(ctrl, _per_input(u_max, ctx.model.nu))  # see _per_input


def _checked(ctrl: Any, ctx: BuildContext) -> Any:
    try:
        ctrl.build(ctx.model)
    except (ValueError, TypeError) as exc:
        raise SpecError(ctx.key, str(exc)) from exc
    return ctrl


def _build_joint_pd(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    joints = actuated_joints(ctx.model)
    ref, ref_resolved = _joint_reference(ctx, joints)
    inertia = joint_inertia(ctx.model, ctx.target, joints)
    kp, kd, design = _pd_gains(ctx, cfg, len(joints), inertia)
    inner = fa.controllers.JointPD(ref, kp, kd, gravity_compensation=cfg["gravity_compensation"])
    ctrl = _checked(_limited(inner, cfg, ctx), ctx)
    return ctrl, {
        "kind": "joint_pd",
        "reference": ref_resolved,
        "kp": kp,
        "kd": kd,
        **design,
        "gravity_compensation": cfg["gravity_compensation"],
        "u_max": cfg["u_max"],
    }


def _build_computed_torque(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    joints = list(range(ctx.model.n_joints))
    ref, ref_resolved = _joint_reference(ctx, joints)
    kp, kd, design = _pd_gains(ctx, cfg, len(joints), None)
    inner = fa.controllers.ComputedTorque(ref, kp, kd)
    ctrl = _checked(_limited(inner, cfg, ctx), ctx)
    return ctrl, {"kind": "computed_torque", "reference": ref_resolved, "kp": kp, "kd": kd,
                  **design, "u_max": cfg["u_max"]}  # fmt: skip


def _build_collocated_pfl(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    joints = actuated_joints(ctx.model)
    ref, ref_resolved = _joint_reference(ctx, joints)
    kp, kd, design = _pd_gains(ctx, cfg, len(joints), None)
    inner = fa.controllers.CollocatedPFL(ref, kp, kd)
    ctrl = _checked(_limited(inner, cfg, ctx), ctx)
    return ctrl, {"kind": "collocated_pfl", "reference": ref_resolved, "kp": kp, "kd": kd,
                  **design, "u_max": cfg["u_max"]}  # fmt: skip


def _build_joint_pd_strain(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    _setpoint_only(ctx, "joint_pd_strain")
    setpoint = float(ctx.target[0])
    g = {k: cfg[k] for k in ("kp", "kd", "ks", "ksd")}
    u_max = _bounds(cfg["u_max"], ctx.model.nu, join(ctx.key, "u_max"))
    ctrl = fa.controllers.JointPDStrainFeedback(setpoint, u_max=u_max, **g)
    try:
        k = ctrl.gain(ctx.model)
    except ValueError as exc:
        raise SpecError(ctx.key, str(exc)) from exc
    _checked(ctrl, ctx)
    return ctrl, {"kind": "joint_pd_strain", "setpoint": setpoint, **g, "u_max": u_max,
                  "K": k.tolist()}  # fmt: skip


def _build_swing_up(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    _setpoint_only(ctx, "swing_up")
    model = ctx.model
    if (model.nx, model.nu) != (4, 1):
        raise SpecError(ctx.key, "swing_up needs a two-link arm with one input (an Acrobot); "
                        f"the model has nx = {model.nx}, nu = {model.nu}")  # fmt: skip
    residual = equilibrium_residual(model, ctx.target)
    if residual > 1e-9:
        raise SpecError("reference.state", f"the balance point is not an equilibrium of the "
                        f"model (|xdot| = {residual:.3g})")  # fmt: skip
    q, r = _lqr_weights(cfg["Q"], cfg["R"], model.nx, model.nu, ctx.key)
    gains = {k: cfg[k] for k in ("k1", "k2", "k3")}
    try:
        ctrl = fa.controllers.swing_up_and_balance(
            model, u_max=cfg["u_max"], Q=q, R=r, level=cfg["level"], x_top=ctx.target, **gains
        )
    except Exception as exc:  # python-control raises several kinds
        raise SpecError(ctx.key, f"swing-up design failed: {exc}") from exc
    _checked(ctrl, ctx)
    return ctrl, {"kind": "swing_up", **gains, "u_max": cfg["u_max"], "Q": q.tolist(),
                  "R": r.tolist(), "level": cfg["level"], "x_top": ctx.target.tolist(),
                  "K": ctrl.K.tolist(), "P": ctrl.P.tolist()}  # fmt: skip


def _pd_fields(kind: str, torque: bool) -> dict[str, Field]:
    """`kp`, `kd` from the registry's `kind` (not required: `natural_frequency` may give
    them), and the CLI's gain design and torque limit."""
    return {
        "kp": from_schema(kind, "kp", required=False, ge=0),
        "kd": from_schema(kind, "kd", required=False, ge=0),
        "natural_frequency": number_or_list(ge=0, doc="or: closed-loop w (rad/s): gains "
                                            + ("J w^2, 2 z w J" if torque else "w^2, 2 z w")),
        "damping_ratio": number(ge=0, default=1.0, doc="closed-loop z (with natural_frequency)"),
        "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
    }  # fmt: skip


CONTROLLERS: dict[str, ControllerEntry] = {
    "zero": ControllerEntry(fields={}, build=_build_zero, passive=True, doc="u = 0 (passive)"),
    "open_loop": ControllerEntry(
        fields={"u": from_schema("open_loop", "u")},
        build=_build_open_loop,
        doc="prescribed inputs",
    ),
    "state_feedback": ControllerEntry(
        fields={
            "K": from_schema("state_feedback", "K", required=False),
            "lqr": table(
                {"Q": matrix(required=True), "R": matrix(required=True)},
                doc="LQR weights; the gain is computed on the nominal model at 'equilibrium'",
            ),
            "equilibrium": state(doc="LQR linearization point (default: the reference)"),
            "u_ff": from_schema("state_feedback", "u_ff", required=False),
            "u_max": from_schema("state_feedback", "u_max", required=False),
            "u_min": from_schema("state_feedback", "u_min", required=False),
            # `wrap` in the registry (per coordinate); one switch for the joint angles here.
            "wrap_angles": boolean(default=True, doc="wrap joint-angle errors into [-pi, pi)"),
        },
        build=_build_state_feedback,
        doc="u = clamp(u_ff - K (x - x_ref)); x_ref is the reference",
    ),
    "joint_pd": ControllerEntry(
        fields={
            **_pd_fields("joint_pd", torque=True),
            "gravity_compensation": from_schema("joint_pd", "gravity_compensation"),
        },
        build=_build_joint_pd,
        doc="collocated PD of each actuated joint to the [reference] (fa.controllers.JointPD)",
    ),
    "computed_torque": ControllerEntry(
        fields=_pd_fields("computed_torque", torque=False),
        build=_build_computed_torque,
        doc="computed torque on the rigid model, every joint actuated (ComputedTorque)",
    ),
    "collocated_pfl": ControllerEntry(
        fields=_pd_fields("collocated_pfl", torque=False),
        build=_build_collocated_pfl,
        doc="collocated partial feedback linearization of the actuated joints (Spong 1994)",
    ),
    "joint_pd_strain": ControllerEntry(
        fields={
            "kp": number(required=True, doc="joint angle gain (N m/rad)"),
            "kd": number(required=True, doc="joint rate gain (N m s/rad)"),
            "ks": number(default=0.0, doc="tip deflection angle w(L)/L gain (N m/rad)"),
            "ksd": number(default=0.0, doc="tip deflection rate gain (N m s/rad)"),
            "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
        },
        build=_build_joint_pd_strain,
        doc="flexible link: joint PD + tip-deflection feedback to a set point",
    ),
    "swing_up": ControllerEntry(
        fields={
            "u_max": from_schema("energy_swing_up", "u_max"),
            "k1": from_schema("energy_swing_up", "k1"),
            "k2": from_schema("energy_swing_up", "k2"),
            "k3": from_schema("energy_swing_up", "k3"),
            "Q": matrix(default=[10.0, 10.0, 1.0, 1.0], doc="LQR state weight of the catch"),
            "R": matrix(default=[1.0], doc="LQR input weight of the catch"),
            "level": number(gt=0, default=600.0, doc="switch when dx' P dx <= level"),
        },
        build=_build_swing_up,
        doc="Acrobot energy swing-up with a recoverable LQR catch: back to the swing-up when "
        "dx' P dx > 2000 (swing_up_and_balance's leave_level)",
    ),
}

# The integral-action kinds live in their own module, which builds on the helpers above.
from .tracking_controllers import TRACKING_CONTROLLERS  # noqa: E402

CONTROLLERS.update(TRACKING_CONTROLLERS)
