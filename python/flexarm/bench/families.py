"""The controller families compared on each task (`FAMILIES[task][name](task) -> Family`).

Every family starts from an untuned but sensible design (`start`), the same for every tuning
method and seed, and is built for the task's nominal model (the controller does not know the
sampled plant). The task limits every controller to its torque limit.

* `pd`: collocated joint PD (`JointPD`) to the target, gains `kp` (N m/rad), `kd` (N m s/rad)
  per joint; on the tracking task with a quintic hub reference.
* `strain_pd`: `JointPDStrainFeedback` (PD plus tip-deflection feedback `ks`, `ksd`).
* `computed_torque`: `ComputedTorque` on the rigid model, natural-frequency gains.
* `lqr`: `StateFeedback.lqr` at the upright, `log10` of the diagonal of `Q` and of `R` tuned.
* `swing_up_lqr`: `swing_up_and_balance`, energy gains `k1`, `k2`, `k3` and the switching
  level (`log10`).
* `mlp`: an `MLP` policy `nx -> 8 (tanh) -> nu`, output `u_max tanh(.)`, inputs
  `x - x_ref` (joint angles wrapped) scaled by 1 (positions) and 3 (rates); all weights
  tuned in `[-3, 3]`, starting from zero (u = 0).
* `fuzzy`: a Takagi-Sugeno fuzzy PD: inputs `z1 = k_p . e_q`, `z2 = k_d . e_qdot` (gains of
  the task's classical start: PD for the link, LQR for balance), three triangular sets per
  input (shoulders outside) with tuned spreads, and nine tuned constant consequents (N m);
  the start (consequents `-(z1 + z2)` at the set centres) equals the linear law inside the
  partition (a triangular partition of unity interpolates a linear function exactly).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .. import controllers as C
from ..references import quintic
from ..tune import Family
from .task import Task

TOP = np.array([math.pi, 0.0, 0.0, 0.0])
_LQR_START = np.array([1.0, 1.0, 0.0, 0.0, 0.0])  # log10: Q = diag(10, 10, 1, 1), R = 1


def _target(task: Task) -> list[float]:
    return list(task.x_ref[: task.nominal.n_joints])


def _joint_reference(task: Task):  # type: ignore[no-untyped-def]
    """What joint-space laws track: the quintic hub move of the tracking task, else the
    task's target."""
    if task.name == "flexible_tip_tracking":
        from .tasks import _TRACK

        return quintic([_TRACK[0]], [_TRACK[1]], _TRACK[2])
    return _target(task)


# Joint-gain families, `kp` and `kd` per joint: (law, start kp, start kd, upper kp, upper kd
# (lower bounds 0), kp unit, kd unit, doc).
_JOINT_GAINS: dict[str, tuple[Callable[..., C.Controller], float, float, float, float, str, str,
                              str]] = {
    "pd": (C.JointPD, 2.0, 1.0, 30.0, 6.0, "N m/rad", "N m s/rad", "joint PD"),
    "computed_torque": (C.ComputedTorque, 4.0, 4.0, 100.0, 20.0, "1/s^2", "1/s",
                        "computed torque on the rigid model"),
}  # fmt: skip


def _joint_gain_family(name: str, task: Task) -> Family:
    law, kp0, kd0, kp_hi, kd_hi, kp_unit, kd_unit, doc = _JOINT_GAINS[name]
    nj = task.nominal.n_joints
    ref = _joint_reference(task)
    return Family(
        name,
        np.r_[np.full(nj, kp0), np.full(nj, kd0)],
        np.zeros(2 * nj),
        np.r_[np.full(nj, kp_hi), np.full(nj, kd_hi)],
        lambda p: law(ref, list(p[:nj]), list(p[nj:])),
        names=[f"kp{i} ({kp_unit})" for i in range(nj)] + [f"kd{i} ({kd_unit})" for i in range(nj)],
        doc=doc,
    )


def pd(task: Task) -> Family:
    return _joint_gain_family("pd", task)


def computed_torque(task: Task) -> Family:
    return _joint_gain_family("computed_torque", task)


def _lqr(task: Task, p: np.ndarray) -> C.StateFeedback:
    return C.StateFeedback.lqr(
        task.nominal, TOP, np.diag(10.0 ** p[:4]), np.eye(1) * 10.0 ** p[4], wrap_angles=True
    )


def _swing_up(task: Task, p: np.ndarray) -> C.Controller:
    return C.swing_up_and_balance(
        task.nominal, task.u_max, k1=p[0], k2=p[1], k3=p[2], level=10.0 ** p[3]
    )


# Families with a fixed parameter vector: (start, lower, upper, parameter names, doc, law
# from the task and the parameters).
_FIXED: dict[str, tuple[list[float], list[float], list[float], list[str], str,
                        Callable[[Task, np.ndarray], C.Controller]]] = {
    "strain_pd": ([2.0, 1.0, 0.0, 0.0], [0.0, 0.0, -20.0, -5.0], [30.0, 6.0, 20.0, 5.0],
                  ["kp (N m/rad)", "kd (N m s/rad)", "ks (N m/rad)", "ksd (N m s/rad)"],
                  "joint PD with tip-deflection feedback",
                  lambda task, p: C.JointPDStrainFeedback(float(task.x_ref[0]), p[0], p[1], p[2],
                                                          p[3])),
    "lqr": (list(_LQR_START), [-2.0] * 5, [3.0] * 5,
            [f"log10 Q{i}" for i in range(4)] + ["log10 R"], "LQR at the upright", _lqr),
    "swing_up_lqr": ([20.0, 5.0, 10.0, 3.0], [1.0, 0.5, 0.5, 1.0], [60.0, 20.0, 40.0, 4.0],
                     ["k1 (1/s^2)", "k2 (1/s)", "k3 (1/(J s))", "log10 level"],
                     "energy swing-up switching to LQR", _swing_up),
}  # fmt: skip


def _fixed_family(name: str, task: Task) -> Family:
    start, lower, upper, names, doc, law = _FIXED[name]
    return Family(
        name,
        np.array(start),
        np.array(lower),
        np.array(upper),
        lambda p: law(task, p),
        names=list(names),
        doc=doc,
    )


def strain_pd(task: Task) -> Family:
    return _fixed_family("strain_pd", task)


def lqr(task: Task) -> Family:
    return _fixed_family("lqr", task)


def swing_up_lqr(task: Task) -> Family:
    return _fixed_family("swing_up_lqr", task)


MLP_HIDDEN = 8


def mlp(task: Task) -> Family:
    model = task.nominal
    sizes = [model.nx, MLP_HIDDEN, model.nu]
    d = C.MLP.flat_size(sizes)
    scale = np.r_[np.ones(model.nq), np.full(model.nq, 3.0)]
    wrap = [i < model.n_joints for i in range(model.nx)]
    u_max = [task.u_max] * model.nu

    def build(p: np.ndarray) -> C.Controller:
        return C.MLP.from_flat(
            sizes,
            p,
            activation="tanh",
            output="tanh",
            input_mean=task.x_ref,
            input_scale=scale,
            wrap=wrap,
            output_scale=u_max,
        )

    return Family(
        "mlp",
        np.zeros(d),
        np.full(d, -3.0),
        np.full(d, 3.0),
        build,
        names=[f"w{i}" for i in range(d)],
        doc=f"MLP {sizes}",
    )


def _fuzzy_gains(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """`(k_q (nx,), k_v (nx,))`: the rows of the classical start acting on positions and on
    rates (PD for the links, LQR for balance)."""
    model = task.nominal
    kq, kv = np.zeros(model.nx), np.zeros(model.nx)
    if task.name.endswith("_balance"):
        k = _lqr(task, _LQR_START).K[0]
        kq[: model.nq], kv[model.nq :] = k[: model.nq], k[model.nq :]
    else:
        kq[0], kv[model.nq] = 2.0, 1.0
    return kq, kv


def fuzzy(task: Task) -> Family:
    model = task.nominal
    kq, kv = _fuzzy_gains(task)
    c_mat = np.vstack([kq, kv])
    wrap = [i < model.n_joints for i in range(model.nx)]
    u = task.u_max

    def build(p: np.ndarray) -> C.Controller:
        s1, s2, cons = p[0], p[1], p[2:]
        sets = C.triangular_partition(0, [-s1, 0.0, s1]) + C.triangular_partition(1, [-s2, 0.0, s2])
        rules = np.array([[a, 3 + b] for a in range(3) for b in range(3)], dtype=float)
        return C.Fuzzy(
            c_mat,
            sets,
            rules,
            consequents=np.c_[np.zeros((9, 2)), cons][:, None, :],
            x_ref=task.x_ref,
            wrap=wrap,
        )

    s_start = np.array([0.5 * u, 0.5 * u])
    centres = np.array([-1.0, 0.0, 1.0])
    cons0 = np.array(
        [-(centres[a] * s_start[0] + centres[b] * s_start[1]) for a in range(3) for b in range(3)]
    )
    start = np.r_[s_start, np.clip(cons0, -u, u)]
    lower = np.r_[0.02 * u, 0.02 * u, np.full(9, -u)]
    upper = np.r_[2.0 * u, 2.0 * u, np.full(9, u)]
    names = ["spread z1", "spread z2"] + [f"c{a}{b} (N m)" for a in range(3) for b in range(3)]
    return Family("fuzzy", start, lower, upper, build, names=names, doc="Takagi-Sugeno fuzzy PD")


FAMILIES: dict[str, dict[str, Callable[[Task], Family]]] = {
    "flexible_rest_to_rest": {"pd": pd, "strain_pd": strain_pd, "mlp": mlp, "fuzzy": fuzzy},
    "flexible_rest_to_rest_noisy": {"pd": pd, "strain_pd": strain_pd, "mlp": mlp, "fuzzy": fuzzy},
    "flexible_tip_tracking": {"pd": pd, "computed_torque": computed_torque},
    "acrobot_swing_up": {"swing_up_lqr": swing_up_lqr, "mlp": mlp},
    "acrobot_balance": {"lqr": lqr, "mlp": mlp, "fuzzy": fuzzy},
    "pendubot_balance": {"lqr": lqr, "mlp": mlp, "fuzzy": fuzzy},
    "flexible_chain_point_to_point": {"pd": pd, "computed_torque": computed_torque, "mlp": mlp},
}


def family(task: Task, name: str) -> Family:
    """The family `name` on `task` (`ValueError` listing the task's families if unknown)."""
    options = FAMILIES.get(task.name, {})
    if name not in options:
        raise ValueError(
            f"controller family {name!r} is not defined for task {task.name}: "
            f"expected one of {sorted(options)}"
        )
    return options[name](task)


__all__ = ["FAMILIES", "family"]
