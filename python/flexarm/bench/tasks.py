"""The benchmark tasks (`TASKS`, name -> `Task`; `task(name)`): version 1 of each under its
plain name, later versions as `name@vN`.

Every task states its plant distribution, actuator, sensors, horizon, metrics and objective
in its `doc`. Sensors: the exact state at each control sample, except
`flexible_rest_to_rest_noisy` (encoder and tachometer noise on the hub through the native
`Disturbed` wrapper) and the version 2 tasks `flexible_rest_to_rest@v2` (that noise,
quantized, and a one-period input delay) and `acrobot_balance@v2` (quantized joint sensors and
a one-period input delay), through the native `SensorActuator` wrapper.
Disturbance pulses are applied as the velocity jump they cause at `t = 0` (an impulse `J`
on the joints gives `qdot(0+) = M(q)^-1 J`): the engine has no external-force input.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..cli import metrics as M
from ..models import Acrobot, FlexibleLink, Link, Pendubot, PlanarChain
from ..rollout import RolloutResult
from .task import PlantSet, Task

# The numbers every task fixes, one row per task: integration step dt (s), steps, control
# period (steps), record period (steps), torque limit u_max (N m per input), failure penalty,
# training and evaluation set sizes. Each task's `doc` states them in words.
_SETTINGS_FIELDS = (
    "dt", "steps", "control_every", "record_every", "u_max", "failure_penalty", "n_train",
    "n_eval",
)  # fmt: skip
_SETTINGS: dict[str, tuple[float, int, int, int, float, float, int, int]] = {
    "flexible_rest_to_rest": (2e-3, 1500, 5, 5, 2.0, 20.0, 16, 64),
    "flexible_tip_tracking": (2e-3, 1250, 5, 5, 2.0, 50.0, 16, 64),
    "acrobot_swing_up": (5e-3, 2400, 2, 4, 20.0, 100.0, 8, 32),
    "acrobot_balance": (5e-3, 800, 2, 4, 10.0, 100.0, 16, 64),
    "pendubot_balance": (5e-3, 800, 2, 4, 10.0, 100.0, 16, 64),
    "flexible_chain_point_to_point": (1e-3, 3000, 10, 10, 3.0, 20.0, 8, 32),
}


def _settings(name: str) -> dict[str, float | int]:
    return dict(zip(_SETTINGS_FIELDS, _SETTINGS[name], strict=True))


def _horizon_if_nan(t_settle: np.ndarray, horizon: float) -> np.ndarray:
    return np.where(np.isfinite(t_settle), t_settle, horizon)


# --- flexible single link, rest to rest -------------------------------------------------

_LINK_TARGET = 1.0  # rad
_LINK_BAND = 0.02  # rad, tip-angle settling band


def _link(tip_mass: float, ei: float, zeta: float, friction: float) -> FlexibleLink:
    return FlexibleLink.classic(
        modes=2, tip_mass=tip_mass, flexural_rigidity=ei, damping_ratio=zeta, hub_friction=friction
    )


def _sample_link(rng: np.random.Generator, n: int, start_spread: float) -> PlantSet:
    tip = 0.1 * rng.uniform(0.5, 2.0, n)
    ei = 10.0 * rng.uniform(0.9, 1.1, n)
    zeta = 0.01 * rng.uniform(0.5, 1.5, n)
    fr = rng.uniform(0.0, 0.02, n)
    theta0 = rng.uniform(-start_spread, start_spread, n)
    models = tuple(_link(*p) for p in zip(tip, ei, zeta, fr, strict=True))
    x0 = np.zeros((n, models[0].nx))
    x0[:, 0] = theta0
    return PlantSet(
        models,
        x0,
        {
            "tip_mass": tip,
            "flexural_rigidity": ei,
            "damping_ratio": zeta,
            "hub_friction": fr,
            "theta0": theta0,
        },
    )


_LABELS = {"tip": ("tip_x", "tip_y"), "tip_angle": ("tip_angle[0]",)}


def _y(res: RolloutResult, name: str) -> np.ndarray:
    """The recorded output `name` (`"tip"`: `(N, T, 2)` tip position, m; `"tip_angle"`:
    `(N, T, 1)`, rad) by its column labels."""
    names = list(res.output_names)
    first = names.index(_LABELS[name][0])
    columns = [names.index(label) for label in _LABELS[name]]
    if columns == list(range(first, first + len(columns))):
        # Adjacent columns: a view, not a copy of the (N, T) records.
        return res.y[..., first : first + len(columns)]
    return res.y[..., columns]


def _rest_to_rest_metrics(res: RolloutResult, plants: PlantSet) -> dict[str, np.ndarray]:
    horizon = float(res.t[-1])
    err = np.subtract(_y(res, "tip_angle")[..., 0], _LINK_TARGET)
    np.abs(err, out=err)  # in place: one (N, T) array less to allocate and fault in
    settle = M.settling_time(res.t, err, _LINK_BAND)
    return {
        "settling_time": _horizon_if_nan(settle, horizon),
        "settled": np.isfinite(settle) & res.ok,
        "tip_vibration": M.tip_vibration(_y(res, "tip"), 0.3),
        "final_tip_error": err[:, -1],
        "peak_torque": M.peak_torque(res.u),
    }


def flexible_rest_to_rest() -> Task:
    nominal = _link(0.1, 10.0, 0.01, 0.01)
    return Task(
        name="flexible_rest_to_rest",
        version=1,
        **_settings("flexible_rest_to_rest"),
        doc=(
            "Flexible single link (`FlexibleLink.classic`, 2 clamped-mass modes, horizontal "
            "plane) moved at rest from theta0 ~ U(-0.1, 0.1) rad to a hub and tip angle of "
            "1 rad. Plants: payload tip_mass 0.1 kg x U(0.5, 2), EI 10 N m^2 x U(0.9, 1.1), "
            "modal damping 1 % x U(0.5, 1.5), hub friction U(0, 0.02) N m s/rad. Actuator: "
            "|u| <= 2 N m, control period 10 ms (zero-order hold), RK4 at 2 ms, horizon 3 s. "
            "Sensors: exact state. Metrics: settling_time (s, tip angle within 0.02 rad of "
            "the target until the end; the horizon if never), tip_vibration (m, RMS over the "
            "last 30 %), final_tip_error (rad), peak_torque (N m). Objective: settling_time "
            "+ 100 tip_vibration + 10 final_tip_error; success: settled."
        ),
        nominal=nominal,
        sample=lambda rng, n: _sample_link(rng, n, 0.1),
        metrics=_rest_to_rest_metrics,
        weights={"settling_time": 1.0, "tip_vibration": 100.0, "final_tip_error": 10.0},
        succeeded=lambda m: m["settled"],
        x_ref=np.r_[_LINK_TARGET, np.zeros(nominal.nx - 1)],
        outputs=("tip_position", "tip_angle"),
    )


# Hub angle and rate as an encoder and a tachometer would give them: 1 mrad and 0.02 rad/s
# standard deviation, 300 rad/s corner frequency (above the two modes, below the 628 rad/s
# control rate). Rows (std, bandwidth rad/s) for the hub angle, then the hub rate.
_HUB_NOISE = ((1e-3, 300.0), (2e-2, 300.0))


def flexible_rest_to_rest_noisy() -> Task:
    base = flexible_rest_to_rest()
    hub_angle, hub_rate = 0, base.nominal.nq
    rows = zip((hub_angle, hub_rate), _HUB_NOISE, strict=True)
    noise = tuple((i, std, bw) for i, (std, bw) in rows)
    return base.replace(
        name="flexible_rest_to_rest_noisy",
        doc=base.doc.replace(
            "Sensors: exact state.",
            "Sensors: the state, with band-limited Gaussian noise on the hub angle (std "
            "1 mrad) and the hub rate (std 0.02 rad/s), corner frequency 300 rad/s, sampled at "
            "the control times (the native `Disturbed` wrapper; seeded by rollout).",
        ),
        sensor_noise=noise,
    )


# Version 2 sensors and actuator (issue 15): an incremental encoder of 4096 counts per turn
# on each joint angle (step 2 pi / 4096 = 1.53 mrad), rates quantized to 0.01 rad/s (a 12-bit
# converter over +-20 rad/s), and a computation delay of one control period (10 ms).
_ENCODER_STEP = 2.0 * math.pi / 4096.0  # rad
_RATE_STEP = 0.01  # rad/s
_DELAY_PERIODS = 1
_SAMPLED_SENSORS = (
    f"joint angles quantized to 2 pi/4096 rad (an encoder of 4096 counts per turn), "
    f"joint rates to {_RATE_STEP} rad/s, the input applied one control period late (u = 0 "
    "over the first period; the native `SensorActuator` wrapper)"
)


def _joint_quantization(nominal: object, joints: int) -> tuple[tuple[int, float], ...]:
    nq = nominal.nq  # type: ignore[attr-defined]
    angles = tuple((i, _ENCODER_STEP) for i in range(joints))
    return angles + tuple((nq + i, _RATE_STEP) for i in range(joints))


def flexible_rest_to_rest_v2() -> Task:
    """Version 2 of `flexible_rest_to_rest`: the noisy hub sensors of
    `flexible_rest_to_rest_noisy`, quantized, and a one-period input delay."""
    noisy = flexible_rest_to_rest_noisy()
    return noisy.replace(
        name="flexible_rest_to_rest",
        version=2,
        doc=noisy.doc.replace(
            "seeded by rollout).",
            f"seeded by rollout), then {_SAMPLED_SENSORS.replace('joint', 'hub')}.",
        ),
        quantization=_joint_quantization(noisy.nominal, 1),
        input_delay=_DELAY_PERIODS,
    )


# --- flexible link, tip trajectory tracking ---------------------------------------------

_TRACK = (0.0, 0.8, 1.5)  # from, to (rad), duration (s)


def tip_reference(t: np.ndarray) -> np.ndarray:
    """The tracking task's tip-angle reference (rad) at times `t` (s): a quintic from 0 to
    0.8 rad in 1.5 s, then held."""
    q0, q1, dur = _TRACK
    s = np.clip(np.asarray(t) / dur, 0.0, 1.0)
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _tracking_metrics(res: RolloutResult, plants: PlantSet) -> dict[str, np.ndarray]:
    tip_angle = _y(res, "tip_angle")[..., 0]
    e = tip_angle - tip_reference(res.t)
    rms = np.sqrt(np.mean(e**2, axis=1))
    return {
        "rms_tip_error": rms,
        "max_tip_error": np.max(np.abs(e), axis=1),
        "peak_torque": M.peak_torque(res.u),
        "tracked": (rms < 0.02) & res.ok,
    }


def flexible_tip_tracking() -> Task:
    nominal = _link(0.1, 10.0, 0.01, 0.01)
    return Task(
        name="flexible_tip_tracking",
        version=1,
        **_settings("flexible_tip_tracking"),
        doc=(
            "Flexible single link (as in flexible_rest_to_rest, same plant distribution, "
            "starting at rest at theta0 = 0): the tip angle should follow a quintic from 0 to "
            "0.8 rad in 1.5 s, then hold, horizon 2.5 s. The map from hub torque to tip angle "
            "is non-minimum phase. Actuator |u| <= 2 N m, 10 ms control period, RK4 at 2 ms. "
            "Sensors: exact state (controllers get the reference as a function of time, e.g. a "
            "hub `quintic`). Metrics: rms_tip_error (rad), max_tip_error (rad), peak_torque "
            "(N m). Objective: 100 rms_tip_error; success: rms_tip_error < 0.02 rad."
        ),
        nominal=nominal,
        sample=lambda rng, n: _sample_link(rng, n, 0.0),
        metrics=_tracking_metrics,
        weights={"rms_tip_error": 100.0},
        succeeded=lambda m: m["tracked"],
        x_ref=np.r_[_TRACK[1], np.zeros(nominal.nx - 1)],
        outputs=("tip_angle",),
    )


# --- Acrobot swing-up and balance ----------------------------------------------------------

_TOP = np.array([math.pi, 0.0, 0.0, 0.0])


def _sample_arm(
    make: Callable[..., object], rng: np.random.Generator, n: int, *, hanging: bool
) -> PlantSet:
    m2 = rng.uniform(0.9, 1.1, n)
    b = rng.uniform(0.0, 0.05, n)
    models = tuple(make(m2=float(a), b1=float(f), b2=float(f)) for a, f in zip(m2, b, strict=True))
    x0 = np.zeros((n, 4))
    if hanging:
        x0[:, :2] = rng.uniform(-0.1, 0.1, (n, 2))
        x0[:, 2:] = rng.uniform(-0.1, 0.1, (n, 2))
        impulse = np.zeros((n, 2))
    else:
        # A disturbance pulse at the upright: the velocity jump qdot = M(q)^-1 J of an impulse
        # J (N m s) on the joints.
        x0[:, :2] = _TOP[:2]
        impulse = rng.uniform(-0.3, 0.3, (n, 2))
        for i, model in enumerate(models):
            x0[i, 2:] = np.linalg.solve(model.mass_matrix(x0[i, :2]), impulse[i])  # type: ignore[attr-defined]
    return PlantSet(
        models,
        x0,
        {"m2": m2, "friction": b, "impulse_1": impulse[:, 0], "impulse_2": impulse[:, 1]},
    )


def _balance_metrics(res: RolloutResult, plants: PlantSet) -> dict[str, np.ndarray]:
    err = M.angle_error_norm(res.x, _TOP, 2)
    horizon = float(res.t[-1])
    settle = M.settling_time(res.t, err, 0.05)
    ok = M.success(res.x, _TOP, res.status, 2, 2, 0.05, 0.5)
    return {
        "settling_time": _horizon_if_nan(settle, horizon),
        "final_error": M.final_error(res.x, _TOP, 2),
        "peak_torque": M.peak_torque(res.u),
        "rms_torque": M.rms_torque(res.u),
        "balanced": ok,
    }


def acrobot_swing_up() -> Task:
    nominal = Acrobot.spong1995()
    return Task(
        name="acrobot_swing_up",
        version=1,
        **_settings("acrobot_swing_up"),
        doc=(
            "Acrobot (Spong 1995 parameters, `Acrobot.spong1995`) from hanging-down starts "
            "(angles and rates U(-0.1, 0.1)) swung up to the upright and balanced. Plants: "
            "m2 x U(0.9, 1.1), joint friction b1 = b2 ~ U(0, 0.05) N m s/rad. Actuator: "
            "|u| <= 20 N m at the elbow, 10 ms control period, RK4 at 5 ms, horizon 12 s. "
            "Sensors: exact state. Metrics: settling_time (s, both angles within 0.05 rad of "
            "the upright until the end; the horizon if never), final_error, peak_torque, "
            "rms_torque (N m). Objective: settling_time + 5 final_error; success: final angles "
            "within 0.05 rad and rates within 0.5 rad/s of the upright."
        ),
        nominal=nominal,
        sample=lambda rng, n: _sample_arm(Acrobot.spong1995, rng, n, hanging=True),
        metrics=_balance_metrics,
        weights={"settling_time": 1.0, "final_error": 5.0},
        succeeded=lambda m: m["balanced"],
        x_ref=_TOP,
    )


def _balance_task(name: str, make: Callable[..., object], nominal: object, label: str) -> Task:
    return Task(
        name=name,
        version=1,
        **_settings(name),
        doc=(
            f"{label} (Spong 1995 parameters) balanced at the upright after a disturbance pulse: "
            "an impulse J ~ U(-0.3, 0.3) N m s on each joint at t = 0, applied as the velocity "
            "jump M(q)^-1 J it causes. Plants: m2 x U(0.9, 1.1), joint friction U(0, 0.05) "
            "N m s/rad. Actuator |u| <= 10 N m, 10 ms control period, RK4 at 5 ms, horizon 4 s. "
            "Sensors: exact state. Metrics as acrobot_swing_up; objective settling_time + 5 "
            "final_error + 0.05 rms_torque; success: back within 0.05 rad and 0.5 rad/s."
        ),
        nominal=nominal,  # type: ignore[arg-type]
        sample=lambda rng, n: _sample_arm(make, rng, n, hanging=False),
        metrics=_balance_metrics,
        weights={"settling_time": 1.0, "final_error": 5.0, "rms_torque": 0.05},
        succeeded=lambda m: m["balanced"],
        x_ref=_TOP,
    )


def acrobot_balance() -> Task:
    return _balance_task("acrobot_balance", Acrobot.spong1995, Acrobot.spong1995(), "Acrobot")


def acrobot_balance_v2() -> Task:
    """Version 2 of `acrobot_balance`: quantized joint sensors and a one-period input delay."""
    base = acrobot_balance()
    return base.replace(
        version=2,
        doc=base.doc.replace("Sensors: exact state.", f"Sensors: {_SAMPLED_SENSORS}."),
        quantization=_joint_quantization(base.nominal, 2),
        input_delay=_DELAY_PERIODS,
    )


def pendubot_balance() -> Task:
    def make(**changes: float) -> Pendubot:
        return Pendubot.spong1995(**changes)

    return _balance_task("pendubot_balance", make, make(), "Pendubot")


# --- two-link flexible chain, point to point ---------------------------------------------

_CHAIN_TARGET = np.array([0.8, -0.6])  # rad


def _chain(tip_mass: float, ei_scale: float) -> PlanarChain:
    link = Link.flexible(
        length=0.5,
        linear_density=1.0,
        flexural_rigidity=5.0 * ei_scale,
        modes=1,
        joint_inertia=0.05,
        damping_ratio=0.02,
    )
    return PlanarChain([link, link.replace(tip_mass=tip_mass)], gravity=(0.0, 0.0))


def _sample_chain(rng: np.random.Generator, n: int) -> PlantSet:
    tip = rng.uniform(0.05, 0.3, n)
    ei = rng.uniform(0.9, 1.1, n)
    models = tuple(_chain(a, b) for a, b in zip(tip, ei, strict=True))
    x0 = np.zeros((n, models[0].nx))
    x0[:, :2] = rng.uniform(-0.05, 0.05, (n, 2))
    return PlantSet(models, x0, {"tip_mass": tip, "ei_scale": ei})


def _chain_metrics(res: RolloutResult, plants: PlantSet) -> dict[str, np.ndarray]:
    x_ref = np.zeros(res.x.shape[2])
    x_ref[:2] = _CHAIN_TARGET
    err = M.angle_error_norm(res.x, x_ref, 2)
    settle = M.settling_time(res.t, err, 0.02)
    return {
        "settling_time": _horizon_if_nan(settle, float(res.t[-1])),
        "settled": np.isfinite(settle) & res.ok,
        "tip_vibration": M.tip_vibration(_y(res, "tip"), 0.3),
        "peak_torque": M.peak_torque(res.u),
    }


def flexible_chain_point_to_point() -> Task:
    nominal = _chain(0.1, 1.0)
    return Task(
        name="flexible_chain_point_to_point",
        version=1,
        **_settings("flexible_chain_point_to_point"),
        doc=(
            "Two-link flexible chain (De Luca-Siciliano kinematics, `PlanarChain` of two 0.5 m "
            "flexible links with one clamped mode each, 0.05 kg m^2 joint inertias, horizontal "
            "plane) moved at rest from near 0 to the joint angles (0.8, -0.6) rad. Plants: "
            "payload U(0.05, 0.3) kg, EI x U(0.9, 1.1). Actuator |u| <= 3 N m per joint, "
            "10 ms control period, RK4 at 1 ms, horizon 3 s. Sensors: exact state. Metrics: "
            "settling_time (s, joint angles within 0.02 rad), tip_vibration (m), peak_torque "
            "(N m). Objective: settling_time + 100 tip_vibration; success: settled."
        ),
        nominal=nominal,
        sample=_sample_chain,
        metrics=_chain_metrics,
        weights={"settling_time": 1.0, "tip_vibration": 100.0},
        succeeded=lambda m: m["settled"],
        x_ref=np.r_[_CHAIN_TARGET, np.zeros(nominal.nx - 2)],
        outputs=("tip_position",),
    )


TASKS: dict[str, Callable[[], Task]] = {
    "flexible_rest_to_rest": flexible_rest_to_rest,
    "flexible_rest_to_rest_noisy": flexible_rest_to_rest_noisy,
    "flexible_rest_to_rest@v2": flexible_rest_to_rest_v2,
    "flexible_tip_tracking": flexible_tip_tracking,
    "acrobot_swing_up": acrobot_swing_up,
    "acrobot_balance": acrobot_balance,
    "acrobot_balance@v2": acrobot_balance_v2,
    "pendubot_balance": pendubot_balance,
    "flexible_chain_point_to_point": flexible_chain_point_to_point,
}


def task(name: str) -> Task:
    """The task called `name` (`ValueError` listing the names if unknown): the plain name is
    version 1, `name@v2` a later version (same plants and metrics, other sensors or
    actuator)."""
    plain = name.removesuffix("@v1")  # the label `flexarm bench list` prints for version 1
    if plain not in TASKS:
        raise ValueError(f"task = {name!r} is unknown: expected one of {sorted(TASKS)}")
    return TASKS[plain]()


__all__ = ["TASKS", "task", "tip_reference"]
