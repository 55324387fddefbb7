"""Per-rollout metrics, computed from the stored trajectories only (so anyone can recompute
them from a results file), and their batch summary.

Notation: `t (T,)` record times (s), `x (N, T, nx)` recorded states, `u (N, T, nu)` recorded
inputs (N m; `u[:, k]` is the input applied from `t[k]` on), `x_ref (nx,)` the reference
state, `nj` the number of joints (the first `nj` coordinates are joint angles, and
`x[..., nq:nq + nj]` their velocities). Joint-angle errors are wrapped into [-pi, pi), so a
joint that wound once round is at its reference. A rollout that failed (non-finite values,
divergence) has NaN records after its failure; every metric below treats NaN as "outside any
band", and reductions over time use only the recorded samples (`nan*` reductions where noted).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..angles import wrap_angle


def angle_error(x: np.ndarray, x_ref: np.ndarray, n_joints: int) -> np.ndarray:
    """`(N, T, nj)` wrapped joint-angle errors `wrap_angle(theta - theta_ref)` (rad)."""
    return wrap_angle(x[..., :n_joints] - x_ref[:n_joints])


def velocity_error(x: np.ndarray, x_ref: np.ndarray, nq: int, n_joints: int) -> np.ndarray:
    """`(N, T, nj)` joint-velocity errors (rad/s)."""
    return x[..., nq : nq + n_joints] - x_ref[nq : nq + n_joints]


def angle_error_norm(x: np.ndarray, x_ref: np.ndarray, n_joints: int) -> np.ndarray:
    """`(N, T)` largest wrapped joint-angle error `max_i |wrap_angle(theta_i - theta_ref,i)|` (rad);
    NaN where the record is NaN."""
    e = np.abs(angle_error(x, x_ref, n_joints))
    out = e.max(axis=-1)
    out[np.isnan(e).any(axis=-1)] = np.nan
    return out


def success(
    x: np.ndarray,
    x_ref: np.ndarray,
    status: np.ndarray,
    nq: int,
    n_joints: int,
    angle_tol: float,
    velocity_tol: float,
    tip: np.ndarray | None = None,
    tip_deflection_tol: float = np.inf,
    tip_rate_tol: float = np.inf,
) -> np.ndarray:
    """`(N,)` bool: the rollout ran to the end (`status == "ok"`) and its final recorded
    state is in the terminal region `|wrap_angle(theta_i - theta_ref,i)| <= angle_tol` (rad) and
    `|thetadot_i - thetadot_ref,i| <= velocity_tol` (rad/s) for every joint `i`; for a flexible
    model (`tip (N, 2)`, `final_tip_deflection`: the largest `|w(L)|` (m) and `|w'(L)|` (m/s)
    over its flexible links at the final record) also `|w(L)| <= tip_deflection_tol` and
    `|dw(L)/dt| <= tip_rate_tol`, so a link still ringing at its tip does not count."""
    final = x[:, -1]
    ea = np.abs(wrap_angle(final[:, :n_joints] - x_ref[:n_joints]))
    ev = np.abs(final[:, nq : nq + n_joints] - x_ref[nq : nq + n_joints])
    inside = (ea <= angle_tol).all(axis=1) & (ev <= velocity_tol).all(axis=1)
    if tip is not None:
        inside &= (tip[:, 0] <= tip_deflection_tol) & (tip[:, 1] <= tip_rate_tol)
    return inside & (status == "ok")


def final_tip_deflection(models: Any, x_last: np.ndarray) -> np.ndarray | None:
    """`(N, 2)`: per rollout the largest tip deflection `|w_i(L)|` (m) and its rate
    `|dw_i(L)/dt|` (m/s) over the flexible links `i` at the states `x_last (N, nx)`, with
    `w_i(L) = sum_j phi_ij(L) delta_ij` from each rollout's own mode shapes (`models`: one
    native model or `N`); `None` for a model without flexible links."""
    one = not isinstance(models, (list, tuple))
    first = models if one else models[0]
    try:
        first.modal_info()
    except ValueError:
        return None
    n, nx = x_last.shape
    nq = nx // 2
    out = np.zeros((n, 2))
    cache: dict[int, list[tuple[int, np.ndarray]]] = {}
    for i in range(n):
        model = first if one else models[i]
        shapes = cache.get(id(model))
        if shapes is None:
            shapes, offset = [], model.n_joints
            for link in model.modal_info():
                k = int(link["n_modes"])
                if k:
                    shapes.append((offset, np.asarray(link["tip_deflection"])))
                offset += k
            cache[id(model)] = shapes
        w = [abs(x_last[i, o : o + v.size] @ v) for o, v in shapes]
        wd = [abs(x_last[i, nq + o : nq + o + v.size] @ v) for o, v in shapes]
        out[i] = (max(w), max(wd)) if shapes else (0.0, 0.0)
    return out


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> np.ndarray:
    """`(N,)` first record time `t_k` (s) such that `err(t_j) < band` for every `j >= k`;
    0 if the error starts and stays inside, NaN if the last sample is not inside (never
    settled). `err (N, T)` is typically `angle_error_norm`; NaN counts as outside."""
    outside = ~(err < band)
    n_t = err.shape[1]
    last_outside = np.where(outside.any(axis=1), n_t - 1 - np.argmax(outside[:, ::-1], axis=1), -1)
    out = np.full(err.shape[0], np.nan)
    settled = last_outside < n_t - 1
    out[settled] = t[last_outside[settled] + 1]
    return out


# Overshoot is a property of a regulation from nearby: from further than this (rad) on some
# joint (a swing-up from hanging), the motion past the target is the manoeuvre, not an overshoot.
OVERSHOOT_START = np.pi / 2


def overshoot(x: np.ndarray, x_ref: np.ndarray, n_joints: int) -> np.ndarray:
    """`(N,)` largest excursion past the reference (rad), over joints:
    `max_i max(0, max_t(-sign(e_i(0)) e_i(t)))` with `e_i` the wrapped angle error of joint
    `i`. A joint that starts exactly at its reference (`e_i(0) = 0`) contributes 0. An absolute
    angle, not a percentage (initial errors in a batch may be arbitrarily small). NaN (not
    meaningful) for a rollout that starts more than `OVERSHOOT_START` from the target on some
    joint."""
    e = angle_error(x, x_ref, n_joints)
    s = np.sign(e[:, :1, :])
    past = np.where(np.isnan(e), -np.inf, -s * e).max(axis=1)  # (N, nj); NaN records skipped
    out = np.maximum(past, 0.0).max(axis=1)
    far = (np.abs(e[:, 0, :]) > OVERSHOOT_START).any(axis=1)
    out[far] = np.nan
    return out


def peak_torque(u: np.ndarray) -> np.ndarray:
    """`(N,)` `max_{t,i} |u_i(t)|` over the recorded inputs (N m), NaN records ignored."""
    a = np.abs(u).reshape(u.shape[0], -1)
    if a.shape[1] == 0:
        return np.full(a.shape[0], np.nan)
    # `fmax` skips NaN (NaN only where a whole rollout is NaN): `nanmax` row by row, in one pass.
    return np.fmax.reduce(a, axis=1)


def rms_torque(u: np.ndarray) -> np.ndarray:
    """`(N,)` `sqrt(mean_t sum_i u_i(t)^2)` over the recorded samples (N m), NaN records
    ignored."""
    return np.sqrt(_nan_reduce((u**2).sum(axis=2), np.nanmean))


def control_energy(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """`(N,)` `integral sum_i u_i(t)^2 dt` by the trapezoid rule on the record times
    (N^2 m^2 s); NaN for a rollout with NaN records."""
    p = (u**2).sum(axis=2)
    return (0.5 * (p[:, 1:] + p[:, :-1]) * np.diff(t)).sum(axis=1)


def final_error(x: np.ndarray, x_ref: np.ndarray, n_joints: int) -> np.ndarray:
    """`(N,)` Euclidean norm of the final state error, joint angles wrapped:
    `|| [wrap_angle(theta - theta_ref), q_flex - q_flex,ref, qdot - qdot_ref] ||` at the last
    record (rad and rad/s mixed, as in the LQR state)."""
    e = x[:, -1] - x_ref
    e[:, :n_joints] = wrap_angle(e[:, :n_joints])
    return np.linalg.norm(e, axis=1)


def tip_vibration(tip: np.ndarray, window: float) -> np.ndarray:
    """`(N,)` residual tip vibration (m): over the last `window` fraction of the records
    (`k >= floor((1 - window) (T - 1))`), the RMS distance of the tip position `p(t)`
    (`tip (N, T, 2)`, the recorded model output `tip_position`, m) from its mean over the
    window: `sqrt(mean_t ||p(t) - mean_t p||^2)`. NaN if the window holds a NaN record."""
    n, n_t, dim = tip.shape
    start = int(np.floor((1.0 - window) * (n_t - 1)))
    count = n_t - start
    # The same bits as one rollout at a time (tests/cli/test_metrics_vectorised.py), laid out
    # so that numpy's loops run along N or time, never along the 2 coordinates (2x faster on a
    # 2048 x 91 window): the records as `(time, dim * N)`, coordinate after coordinate, whose
    # mean over time numpy sums record after record (as it does a single rollout's `(time,
    # dim)` window; at least 2 columns, so no axis is dropped, which would make it a pairwise
    # sum); the squared distance adds the coordinates in order; its mean over time is numpy's
    # pairwise sum along a contiguous `(N, time)` row. The copy is overwritten, never `tip`.
    d = np.empty((count, dim * n))
    for c in range(dim):
        d[:, c * n : (c + 1) * n] = tip[:, start:, c].T
    finite = np.logical_and.reduce(np.isfinite(d), axis=0).reshape(dim, n).all(axis=0)
    with np.errstate(invalid="ignore", over="ignore"):
        np.subtract(d, d.mean(axis=0), out=d)
        d *= d
        spread = d[:, :n].copy()
        for c in range(1, dim):
            spread += d[:, c * n : (c + 1) * n]
        out = np.sqrt(np.ascontiguousarray(spread.T).mean(axis=1))
    out[~finite] = np.nan
    return out


def energy_drift(energy: np.ndarray) -> np.ndarray:
    """`(N,)` `max_t |E(t) - E(0)| / |E(0)|` with `E = kinetic + potential` (J), `energy
    (N, T, 2)` the recorded model output `energy` (kinetic, potential): the relative energy
    error of a passive (unforced) run, a check of the integrator (with friction it also
    measures the dissipated energy). NaN if `E(0) = 0` or a record is NaN."""
    n = energy.shape[0]
    out = np.full(n, np.nan)
    total = energy[..., 0] + energy[..., 1]
    for i in range(n):
        e = total[i]
        if not np.isfinite(e).all():
            continue
        if e[0] != 0.0:
            out[i] = np.abs(e - e[0]).max() / abs(e[0])
    return out


def _nan_reduce(a: np.ndarray, fn: Callable[..., np.ndarray]) -> np.ndarray:
    out = np.full(a.shape[0], np.nan)
    has = ~np.isnan(a).all(axis=1)
    if has.any():
        out[has] = fn(a[has], axis=1)
    return out


# Units of each metric column, for tables and plots.
UNITS = {
    "success": "",
    "settling_time": "s",
    "overshoot": "rad",
    "peak_torque": "N m",
    "rms_torque": "N m",
    "control_energy": "N^2 m^2 s",
    "final_error": "rad, rad/s, m (norm)",
    "tip_vibration": "m",
    "final_tip_deflection": "m",
    "final_tip_rate": "m/s",
    "energy_drift": "1 (relative)",
}


def units(input_unit: str = "N m") -> dict[str, str]:
    """`UNITS` for a model whose inputs are in `input_unit` (`"V"` for a voltage-driven
    motor: the input metrics are then in volts)."""
    if input_unit == "N m":
        return UNITS
    return {**UNITS, "peak_torque": input_unit, "rms_torque": input_unit,
            "control_energy": f"{input_unit}^2 s"}  # fmt: skip


def compute(
    t: np.ndarray,
    x: np.ndarray,
    u: np.ndarray,
    status: np.ndarray,
    x_ref: np.ndarray,
    *,
    nq: int,
    n_joints: int,
    options: Mapping[str, Any],
    tip: np.ndarray | None = None,
    energy: np.ndarray | None = None,
    deflection: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Every metric per rollout that means something for the run (columns of the metrics
    table, units in `UNITS`). `tip (N, T, 2)`: the recorded tip positions; `deflection (N,
    2)`: `final_tip_deflection` of a flexible model (tip vibration, the final tip deflection
    and rate, and the tip bands of success are reported for flexible models only); `energy
    (N, T, 2)`: the recorded kinetic and potential energy (given for passive runs only).
    `overshoot` is left out when no rollout starts near the target (a swing-up)."""
    err = angle_error_norm(x, x_ref, n_joints)
    ok = success(
        x, x_ref, status, nq, n_joints, options["angle_tol"], options["velocity_tol"],
        tip=deflection, tip_deflection_tol=options.get("tip_deflection_tol", np.inf),
        tip_rate_tol=options.get("tip_rate_tol", np.inf),
    )  # fmt: skip
    out = {
        "success": ok,
        "settling_time": settling_time(t, err, options["settle_band"]),
        "overshoot": overshoot(x, x_ref, n_joints),
        "peak_torque": peak_torque(u),
        "rms_torque": rms_torque(u),
        "control_energy": control_energy(t, u),
        "final_error": final_error(x, x_ref, n_joints),
    }
    if np.isnan(out["overshoot"]).all():
        del out["overshoot"]
    if u.shape[2] == 0:
        for name in ("peak_torque", "rms_torque", "control_energy"):
            del out[name]
    if tip is not None and deflection is not None:
        out["tip_vibration"] = tip_vibration(tip, options["tip_window"])
    if deflection is not None:
        out["final_tip_deflection"] = deflection[:, 0]
        out["final_tip_rate"] = deflection[:, 1]
    if energy is not None:
        out["energy_drift"] = energy_drift(energy)
    return out


def summarize(metrics: Mapping[str, np.ndarray], input_unit: str = "N m") -> list[dict[str, Any]]:
    """One row per metric: `n` (finite values), mean, p5, p50, p95 over the rollouts with a
    finite value; for `success` the rate (fraction of rollouts). `input_unit` labels the
    input metrics (`"V"` for a voltage-driven motor)."""
    unit_of = units(input_unit)
    rows = []
    for name, values in metrics.items():
        v = np.asarray(values, dtype=np.float64)
        finite = v[np.isfinite(v)]
        row: dict[str, Any] = {"metric": name, "unit": unit_of.get(name, ""), "n": finite.size}
        if finite.size:
            p5, p50, p95 = np.percentile(finite, [5, 50, 95])
            row.update(mean=finite.mean(), p5=p5, p50=p50, p95=p95)
        else:
            row.update(mean=np.nan, p5=np.nan, p50=np.nan, p95=np.nan)
        rows.append(row)
    return rows


def format_summary(rows: list[dict[str, Any]], n: int) -> str:
    """The summary as an aligned text table (columns as wide as their longest entry)."""
    shown = [r for r in rows if r["metric"] != "success"]
    wm = max([len("metric"), *(len(r["metric"]) for r in shown)])
    wu = max([len("unit"), *(len(r["unit"]) for r in shown)])
    head = (f"{'metric':<{wm}} {'unit':<{wu}} {'n':>6} {'mean':>11} {'p5':>11} {'p50':>11} "
            f"{'p95':>11}")  # fmt: skip
    lines = [head, "-" * len(head)]
    for r in shown:
        cells = " ".join(f"{r[k]:>11.4g}" for k in ("mean", "p5", "p50", "p95"))
        lines.append(f"{r['metric']:<{wm}} {r['unit']:<{wu}} {r['n']:>6} {cells}")
    for r in rows:
        if r["metric"] == "success":
            rate = r["mean"]
            lines.append(f"success rate: {rate:.1%} ({round(rate * n)} of {n})")
    return "\n".join(lines)
