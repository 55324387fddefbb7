"""Spec entries of the controller kinds of issue 16: `pid` (per-input PID on the actuated
joint angles, `fa.controllers.PID.on_joints`) and `lqi` (LQR with integrators on the actuated
joint angles, `fa.controllers.LQI.design`), both regulating to the [reference] set point, and
`disturbed` (any other kind, given as the `inner` table, with input or measurement
disturbances: `fa.controllers.Disturbed`). The fields come from the Rust schema
(`from_schema`) where the kind has them."""

from __future__ import annotations

from typing import Any

import numpy as np

import flexarm as fa
from flexarm.controllers import actuated_joints, equilibrium_residual

from .controllers import (
    BuildContext,
    ControllerEntry,
    _as_square,
    _bounds,
    _checked,
    _per_input,
    _setpoint_only,
    from_schema,
)
from .fields import (
    Field,
    SpecError,
    _fail,
    boolean,
    choice,
    integer,
    join,
    matrix,
    number,
    number_or_list,
    string,
    table,
)

_WINDUP = choice(
    ("clamp", "none"),
    default="clamp",
    doc="clamp: an integrator stops while it pushes a saturated input further out",
)


def _joint_outputs(model: fa.Model) -> tuple[list[int], np.ndarray]:
    joints = actuated_joints(model)
    C = np.zeros((len(joints), model.nx))
    for row, j in enumerate(joints):
        C[row, j] = 1.0
    return joints, C


def _build_pid(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    _setpoint_only(ctx, "pid")
    model, nu = ctx.model, ctx.model.nu
    joints, _ = _joint_outputs(model)
    reference = ctx.target[joints]
    gains = {}
    for name in ("kp", "ki", "kd", "tf"):
        gains[name] = _bounds(cfg[name], nu, join(ctx.key, name))
    u_max = _bounds(cfg["u_max"], nu, join(ctx.key, "u_max"))
    try:
        ctrl = fa.controllers.PID.on_joints(
            model, reference, **{k: _per_input(v, nu) for k, v in gains.items()},
            u_max=_per_input(u_max, nu), anti_windup=cfg["anti_windup"],
        )  # fmt: skip
    except (ValueError, TypeError) as exc:
        raise SpecError(ctx.key, str(exc)) from exc
    _checked(ctrl, ctx)
    return ctrl, {"kind": "pid", "joints": joints, "reference": reference.tolist(), **gains,
                  "u_max": u_max, "anti_windup": cfg["anti_windup"]}  # fmt: skip


def _build_lqi(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    _setpoint_only(ctx, "lqi")
    model = ctx.model
    nx, nu = model.nx, model.nu
    joints, C = _joint_outputs(model)
    x_eq = ctx.target
    residual = equilibrium_residual(model, x_eq)
    if residual > 1e-9:
        raise SpecError(
            "reference.state",
            f"lqi linearizes at the set point, which is not an equilibrium (|xdot| = "
            f"{residual:.3g})",
        )
    q = _as_square(cfg["lqr"]["Q"], nx, join(ctx.key, "lqr.Q"))
    r = _as_square(cfg["lqr"]["R"], nu, join(ctx.key, "lqr.R"))
    qi = _as_square(cfg["Qi"], len(joints), join(ctx.key, "Qi"))
    u_max = _bounds(cfg["u_max"], nu, join(ctx.key, "u_max"))
    try:
        ctrl = fa.controllers.LQI.design(
            model, C, x_eq[joints], x_eq=x_eq, Q=q, R=r, Qi=qi, u_max=_per_input(u_max, nu),
            anti_windup=cfg["anti_windup"],
        )  # fmt: skip
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise SpecError(join(ctx.key, "lqr"), f"LQI design failed: {exc}") from exc
    _checked(ctrl, ctx)
    return ctrl, {"kind": "lqi", "joints": joints, "K": ctrl.K.tolist(), "Ki": ctrl.Ki.tolist(),
                  "lqr": {"Q": q.tolist(), "R": r.tolist()}, "Qi": qi.tolist(),
                  "reference": x_eq[joints].tolist(), "u_max": u_max,
                  "anti_windup": cfg["anti_windup"]}  # fmt: skip


def _inner_controller(**kw: Any) -> Field:
    """A nested `[controller]` table of any kind but `disturbed`, checked with that kind's
    fields."""
    expected = "a table with a controller 'kind'"

    def check(value: Any, key: str) -> dict[str, Any]:
        from .controllers import CONTROLLERS
        from .fields import check_table

        if not isinstance(value, dict) or not isinstance(value.get("kind"), str):
            raise _fail(key, expected, value)
        kind = value["kind"]
        kinds = sorted(k for k in CONTROLLERS if k != "disturbed")
        if kind not in kinds:
            raise SpecError(join(key, "kind"), f"expected one of {', '.join(kinds)}, got "
                            f"{kind!r}")  # fmt: skip
        rest = {k: v for k, v in value.items() if k != "kind"}
        return {"kind": kind, **check_table(rest, CONTROLLERS[kind].fields, key)}

    return Field(check, expected, **kw)


_CHANNELS = {0: "input", 1: "measurement", 2: "coordinate"}


def _rows(cfg: dict[str, Any], name: str, width: int, key: str) -> list[list[float]]:
    rows = cfg[name]
    if rows is None:
        return []
    rows = [rows] if rows and not isinstance(rows[0], list) else rows
    for i, row in enumerate(rows):
        if len(row) != width or row[0] not in _CHANNELS or float(row[1]) != int(row[1]):
            raise SpecError(
                f"{join(key, name)}[{i}]",
                f"expected [channel (0 input, 1 measurement, 2 coordinate), index, ...] "
                f"with {width} numbers, got {row}",
            )
    return rows


def _build_disturbed(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    from .controllers import CONTROLLERS

    inner_cfg = cfg["inner"]
    inner_ctx = BuildContext(model=ctx.model, target=ctx.target, key=join(ctx.key, "inner"),
                             reference=ctx.reference)  # fmt: skip
    inner, inner_resolved = CONTROLLERS[inner_cfg["kind"]].build(inner_ctx, inner_cfg)
    C = fa.controllers
    items: list[Any] = []
    for r in _rows(cfg, "steps", 4, ctx.key):
        items.append(C.Step(r[2], r[3], int(r[1]), _CHANNELS[int(r[0])]))
    for r in _rows(cfg, "pulses", 5, ctx.key):
        items.append(C.Pulse(r[2], r[3], r[4], int(r[1]), _CHANNELS[int(r[0])]))
    for r in _rows(cfg, "noise", 4, ctx.key):
        items.append(C.Noise(r[2], r[3], int(r[1]), _CHANNELS[int(r[0])]))
    try:
        ctrl = C.Disturbed(inner, items, seed=cfg["seed"])
    except (ValueError, TypeError) as exc:
        raise SpecError(ctx.key, str(exc)) from exc
    _checked(ctrl, ctx)
    return ctrl, {"kind": "disturbed", "inner": inner_resolved, "steps": cfg["steps"],
                  "pulses": cfg["pulses"], "noise": cfg["noise"], "seed": cfg["seed"]}  # fmt: skip


def _build_trajectory_tracking(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    """The linear stable inverse of the `trajectory` move of `output` (deviation coordinates
    of the linearization at rest, `x = 0`), then feedforward plus LQR around `x_d(t)`
    (constant, or along the trajectory with `time_varying`). The rollout's time 0 is the
    trajectory's `-t_pre`; the [reference] state must be the move's end rest state."""
    from flexarm import inversion as inv
    from flexarm.errors import ParameterError

    _setpoint_only(ctx, "trajectory_tracking")
    model = ctx.model
    nx, nu = model.nx, model.nu
    traj = cfg["trajectory"]
    tkey = join(ctx.key, "trajectory")
    x_eq = np.zeros(nx)
    if traj["duration"] / traj["dt"] > _MAX_SAMPLES:
        raise SpecError(
            join(tkey, "dt"),
            f"duration / dt = {traj['duration'] / traj['dt']:.3g} samples of the move; "
            f"expected at most {_MAX_SAMPLES:.0e} (a larger dt or a shorter move)",
        )
    try:
        A, B, Cm = inv.linear_system(model, traj["output"], x_eq)
        move = inv.RestToRest(traj["y0"], traj["y1"], traj["duration"],
                              smoothness=traj["smoothness"])  # fmt: skip
        res = inv.stable_inversion(A, B, Cm, move, dt=traj["dt"], accuracy=traj["accuracy"])
    except (ParameterError, ValueError) as exc:
        raise SpecError(tkey, str(exc)) from exc
    end = np.asarray(res.x[-1]) + x_eq
    if np.max(np.abs(end - ctx.target)) > 1e-6 * max(1.0, float(np.max(np.abs(end)))):
        raise SpecError(
            "reference.state",
            "trajectory_tracking ends at the move's final rest state; expected "
            f"{np.round(end, 9).tolist()}, got {ctx.target.tolist()}",
        )
    q = _as_square(cfg["lqr"]["Q"], nx, join(ctx.key, "lqr.Q"))
    r = _as_square(cfg["lqr"]["R"], nu, join(ctx.key, "lqr.R"))
    try:
        if cfg["time_varying"]:
            K = inv.time_varying_lqr(model, np.asarray(res.x) + x_eq, res.u, traj["dt"], q, r)
        else:
            K = fa.lqr(model, x_eq, q, r)
    except Exception as exc:  # python-control raises several kinds
        raise SpecError(join(ctx.key, "lqr"), f"LQR design failed: {exc}") from exc
    u_max = _bounds(cfg["u_max"], nu, join(ctx.key, "u_max"))
    tracking = fa.controllers.TrajectoryTracking
    ctrl = tracking.from_inversion(res, K, x_eq=x_eq, u_max=_per_input(u_max, nu))
    _checked(ctrl, ctx)
    resolved = {
        "kind": "trajectory_tracking", "trajectory": dict(traj), "t_pre": res.t_pre,
        "t_post": res.t_post, "t_start": float(res.t[0]), "lqr": {"Q": q.tolist(),
        "R": r.tolist()}, "time_varying": cfg["time_varying"], "u_max": u_max,
    }  # fmt: skip
    if not cfg["time_varying"]:
        resolved["K"] = np.asarray(K).tolist()
    return ctrl, resolved


def _build_output_linearization(ctx: BuildContext, cfg: dict[str, Any]) -> tuple[Any, dict]:
    """`y'' = v` on the output, regulated to its value at the [reference] set point."""
    from flexarm.controllers.io_linearization import output_map
    from flexarm.errors import ParameterError

    _setpoint_only(ctx, "output_linearization")
    model = ctx.model
    okey = join(ctx.key, "output")
    try:
        C = output_map(model, cfg["output"])
    except (ParameterError, ValueError) as exc:
        raise SpecError(okey, str(exc)) from exc
    if C.shape[0] != model.nu:
        raise SpecError(okey, f"expected one output per input ({model.nu}), got {C.shape[0]}")
    y_r = (C @ ctx.target[: model.nq]).tolist()
    C_ = fa.controllers
    law = C_.OutputLinearization.from_natural_frequency(
        cfg["output"], fa.references.setpoint(y_r), cfg["natural_frequency"],
        cfg["damping_ratio"], n=model.nu,
    )  # fmt: skip
    u_max = _bounds(cfg["u_max"], model.nu, join(ctx.key, "u_max"))
    ctrl = law if u_max is None else C_.Saturated(law, _per_input(u_max, model.nu))
    _checked(ctrl, ctx)
    return ctrl, {"kind": "output_linearization", "output": cfg["output"], "setpoint": y_r,
                  "kp": np.atleast_1d(law.kp).tolist(), "kd": np.atleast_1d(law.kd).tolist(),
                  "natural_frequency": cfg["natural_frequency"],
                  "damping_ratio": cfg["damping_ratio"], "u_max": u_max}  # fmt: skip


# The trajectory is held in memory as (n, nx) samples (and (n, nu, nx) gains).
_MAX_SAMPLES = 1e6

_TRAJECTORY = {
    "output": string(
        default="tip_angle", doc="the tracked output (tip_angle, point:<alpha>, joint, ...)"
    ),  # fmt: skip
    "y0": number(default=0.0, doc="start value of the output (rad)"),
    "y1": number(required=True, doc="end value of the output (rad)"),
    "duration": number(gt=0, required=True, doc="move time (s); pre-/post-actuation added"),
    "smoothness": integer(ge=1, default=3, doc="continuous derivatives of the move"),
    "accuracy": number(
        gt=0, le=0.5, default=1e-6, doc="window ends' distance from rest, relative"
    ),  # fmt: skip
    "dt": number(gt=0, default=1e-3, doc="sample interval of x_d, u_ff (and K) (s)"),
}


TRACKING_CONTROLLERS: dict[str, ControllerEntry] = {
    "pid": ControllerEntry(
        fields={
            "kp": from_schema("pid", "kp", ge=0),
            "ki": from_schema("pid", "ki", ge=0),
            "kd": from_schema("pid", "kd", ge=0),
            "tf": from_schema("pid", "tf", ge=0),
            "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
            "anti_windup": _WINDUP,
        },
        build=_build_pid,
        doc="per-input PID of the actuated joint angles to the [reference] set point, the "
        "rate from the joint velocities (fa.controllers.PID.on_joints)",
    ),
    "lqi": ControllerEntry(
        fields={
            "lqr": table(
                {"Q": matrix(required=True), "R": matrix(required=True)},
                required=True,
                doc="LQR state and input weights at the [reference] set point",
            ),
            "Qi": matrix(
                default=[1.0],
                doc="weight of the joint-angle integrators (one per actuated joint)",
            ),
            "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
            "anti_windup": _WINDUP,
        },
        build=_build_lqi,
        doc="LQR with integral action on the actuated joint angles (fa.controllers.LQI)",
    ),
    "disturbed": ControllerEntry(
        fields={
            "inner": _inner_controller(
                required=True, doc="the disturbed controller: a table with its own kind and keys"
            ),  # fmt: skip
            "steps": matrix(
                doc="rows [channel, index, t_on (s), amplitude]; channel 0: "
                "input (N m), 1: measured state component, 2: generalized force on "
                "coordinate index of q (joint or modal)"
            ),  # fmt: skip
            "pulses": matrix(doc="rows [channel, index, t_on (s), duration (s), amplitude]"),
            "noise": matrix(
                doc="rows [channel, index, std, bandwidth (rad/s)]: band-limited "
                "Gaussian noise, per rollout"
            ),  # fmt: skip
            "seed": integer(ge=0, default=0, doc="noise seed (with each rollout's index)"),
        },
        build=_build_disturbed,
        doc="another kind (inner) with torque, measurement or generalized-force steps, "
        "pulses and noise (fa.controllers.Disturbed)",
    ),
    "trajectory_tracking": ControllerEntry(
        fields={
            "trajectory": table(
                _TRAJECTORY, required=True, doc="the stable-inversion move of one output"
            ),  # fmt: skip
            "lqr": table(
                {"Q": matrix(required=True), "R": matrix(required=True)},
                required=True,
                doc="LQR weights of the feedback around x_d(t)",
            ),
            "time_varying": boolean(
                default=False,
                doc="LQR gains along x_d(t) (time_varying_lqr), not the constant one at rest",
            ),
            "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
        },
        build=_build_trajectory_tracking,
        doc="stable inversion of a rest-to-rest output move plus LQR around x_d(t) "
        "(fa.controllers.TrajectoryTracking); time 0 is the trajectory's -t_pre",
    ),
    "output_linearization": ControllerEntry(
        fields={
            "output": string(
                default="reflected_tip",
                doc="an output linear in q, one per "
                "input: reflected_tip, point:<alpha> (alpha < critical), ...",
            ),  # fmt: skip
            "natural_frequency": number(
                gt=0, required=True, doc="outer loop w (rad/s): kp = w^2, kd = 2 z w"
            ),  # fmt: skip
            "damping_ratio": number(ge=0, default=1.0, doc="outer loop z"),
            "u_max": number_or_list(ge=0, doc="torque limit (N m), default none"),
        },
        build=_build_output_linearization,
        doc="input-output linearization y'' = v of a minimum-phase output, to its value at "
        "the [reference] set point (fa.controllers.OutputLinearization)",
    ),
}
