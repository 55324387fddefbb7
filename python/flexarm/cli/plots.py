"""Figures from a results file alone (arrays + metadata): an overview figure and an animation.

The arm is drawn from the stored states with the model's own kinematics: the model is rebuilt
from the metadata (`flexarm.results.native_model`, per rollout when a sweep changes one of its
parameters) and `flexarm._flexpy.deformed_shapes` gives every link's points (rigid links
straight, flexible links deformed by their modal coordinates), so no chain geometry is
re-derived here. Matplotlib runs on the Agg backend.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import _flexpy
from .._io import atomic_write
from ..angles import wrap_angle
from ..results import input_labels, native_model, python_model
from . import metrics as mx

# Points per flexible link in drawings (rigid-only models are drawn with 2, the joints).
POINTS_PER_LINK = 24


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def model_of(metadata: Mapping[str, Any], arrays: Mapping[str, np.ndarray], i: int):  # type: ignore[no-untyped-def]
    """The native model of rollout `i` (the sweep's value substituted when there is one)."""
    return native_model(dict(metadata), dict(arrays), i)


def input_names_of(metadata: Mapping[str, Any], nu: int) -> list[str]:
    """The input labels of a results file written without them (`flexarm rollout`, older
    files): from the model rebuilt from its metadata (`flexarm.results.input_labels`), or
    `input k` if it cannot be rebuilt."""
    try:
        labels = input_labels(python_model(dict(metadata)))
    except (ValueError, TypeError, KeyError):
        labels = []
    return labels if len(labels) == nu else [f"input {j + 1}" for j in range(nu)]


def points_per_link(model: Any) -> int:
    """2 for models whose links are all rigid, else `POINTS_PER_LINK`."""
    rigid = model.nq == model.n_joints or model.family in ("two_link", "flexible_joint_arm")
    return 2 if rigid else POINTS_PER_LINK


def arm_points(model: Any, x: np.ndarray, k: int | None = None) -> np.ndarray:
    """Polyline of the arm for states `x (T, nx)` of `model` (native): `(T, P, 2)` points from
    the base (at the origin) to the tip (m), `k` per link (`joint_points` gives the joints)."""
    k = points_per_link(model) if k is None else k
    q = np.ascontiguousarray(x[:, : model.nq])
    shapes = _flexpy.deformed_shapes(model, q, k)  # (T, L, k, 2)
    pieces = [shapes[:, 0]] + [shapes[:, j, 1:] for j in range(1, shapes.shape[1])]
    return np.concatenate(pieces, axis=1)


def joint_points(n_links: int, k: int) -> list[int]:
    """Indices of the base, the joints and the tip in `arm_points`' polyline."""
    return [j * (k - 1) for j in range(n_links + 1)]


def tip_trajectory(metadata: Mapping[str, Any], arrays: Mapping[str, np.ndarray], i: int):
    """`(T, 2)` tip positions of rollout `i` (m), from the model's drawing geometry."""
    return arm_points(model_of(metadata, arrays, i), arrays["x"][i])[:, -1]


def tip_deflections(model: Any, x: np.ndarray) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Per flexible link `i`: `(i, w_i(L) (T,), dw_i(L)/dt (T,))`, its tip deflection off the
    undeformed link (m) and its rate (m/s), `w(L) = sum_j phi_j(L) delta_j` from its modal
    coordinates in `x (T, nx)`."""
    try:
        info = model.modal_info()
    except ValueError:
        return []
    out = []
    offset = model.n_joints
    for i, link in enumerate(info):
        n = int(link["n_modes"])
        if n:
            phi = np.asarray(link["tip_deflection"])
            rates = x[:, model.nq + offset : model.nq + offset + n]
            out.append((i, x[:, offset : offset + n] @ phi, rates @ phi))
        offset += n
    return out


def _save(fig: Any, path: Path, dpi: int = 100) -> Path:
    plt = _pyplot()
    try:
        atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return path


def _title(metadata: Mapping[str, Any], n: int) -> str:
    model = metadata["model"]
    name = model["kind"] + (f".{model['preset']}" if model.get("preset") else "")
    sweep = metadata.get("sweep")
    extra = f", sweep over {sweep['parameter']}" if sweep else ""
    return f"{name}, {metadata['controller']['kind']}, {n} rollouts{extra}"


HIST_ORDER = ("settling_time", "peak_torque", "final_error", "energy_drift", "tip_vibration",
              "control_energy", "overshoot")  # fmt: skip


def _break_wraps(*series: np.ndarray, angle: np.ndarray) -> list[np.ndarray]:
    """Copies of `series` with NaN where the wrapped `angle` jumps by more than pi, so lines
    are not drawn across the +-pi seam."""
    jump = np.concatenate([[False], np.abs(np.diff(angle)) > np.pi])
    out = []
    for s in series:
        s = np.array(s, dtype=np.float64)
        s[jump] = np.nan
        out.append(s)
    return out


def reference_of(metadata: Mapping[str, Any], t: np.ndarray) -> tuple[list[int], np.ndarray] | None:
    """`(joints, q_ref (T, len(joints)))`: the joint reference a tracking controller followed
    (from the controller's resolved `reference` in the metadata), or `None` for regulation to
    a set point (errors are then measured from the target)."""
    ref = (metadata.get("controller") or {}).get("reference")
    if not isinstance(ref, dict) or ref.get("kind", "setpoint") == "setpoint":
        return None
    from .spec.references import reference_from_resolved

    q, _, _ = reference_from_resolved(ref).eval(t)
    return list(ref["joints"]), np.asarray(q).reshape(t.size, -1)


def _joint_panel(ax: Any, t: np.ndarray, x: np.ndarray, target: np.ndarray, j: int,
                 names: Sequence[str], tracking: tuple[list[int], np.ndarray] | None,
                 picked: np.ndarray, colors: Any, nj: int) -> None:  # fmt: skip
    """Joint `j` over time: with the reference it tracked (tracking tasks), else its wrapped
    error from the target."""
    if tracking is not None and j in tracking[0]:
        for c, i in zip(colors, picked, strict=True):
            ax.plot(t, x[i, :, j], color=c, lw=0.8)
        ax.plot(t, tracking[1][:, tracking[0].index(j)], "k--", lw=1.4, label="reference")
        ax.legend(fontsize=8, loc="best")
        ax.set(xlabel="t (s)", ylabel=f"{names[j]} (rad)", title=f"joint {j + 1}: output and "
               "reference")  # fmt: skip
        return
    err = mx.angle_error(x, target, nj)
    for c, i in zip(colors, picked, strict=True):
        ax.plot(t, *_break_wraps(err[i, :, j], angle=err[i, :, j]), color=c, lw=0.8)
    ax.set(xlabel="t (s)", ylabel=f"wrapped {names[j]} error (rad)",
           title=f"joint {j + 1}: error from the target {target[j]:.4g} rad")  # fmt: skip


def overview(arrays: Mapping[str, np.ndarray], metadata: Mapping[str, Any], path: Path,
             shown: int = 16) -> Path:  # fmt: skip
    """The overview of a results file. Row 1: joint 1 and joint 2 over time (output and
    reference for a tracking task, else the wrapped error from the target; a one-link flexible
    arm shows its tip deflection instead of joint 2), and every input. Row 2: the phase
    portrait of joint 1, the tip deflection of each flexible link over time (rigid models:
    the phase portrait of joint 2), the tip trajectories. Line plots draw `shown` rollouts,
    coloured by the swept parameter if any. Row 3, for batches only: histograms of two
    metrics and a success map (initial offsets, or swept value and offset, coloured by
    success)."""
    plt = _pyplot()
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    t, x, u = arrays["t"], arrays["x"], arrays["u"]
    target = np.asarray(arrays["target"]) if "target" in arrays else x[0, -1]
    meta_model = metadata["model"]
    nq, nj = meta_model["nq"], meta_model["n_joints"]
    names = meta_model.get("state_names") or [f"x{j}" for j in range(x.shape[2])]
    n = x.shape[0]
    batch = n > 1
    picked = np.unique(np.linspace(0, n - 1, min(shown, n)).round().astype(int))
    cmap = plt.get_cmap("viridis")
    colors = cmap(np.linspace(0.0, 0.9, len(picked))) if batch else ["tab:blue"]
    sweep = metadata.get("sweep")
    sv = arrays.get("sweep_values") if sweep else None
    if sv is not None:
        norm = Normalize(sv.min(), sv.max() if sv.max() > sv.min() else sv.min() + 1.0)
        colors = cmap(norm(sv[picked]))
    tracking = reference_of(metadata, t)
    models = {int(i): model_of(metadata, arrays, int(i)) for i in picked}
    deflections = {i: tip_deflections(m, x[i]) for i, m in models.items()}
    flexible = any(deflections.values())

    rows = 3 if batch else 2
    fig, axes = plt.subplots(rows, 3, figsize=(13, 3.4 * rows), layout="constrained")
    _joint_panel(axes[0, 0], t, x, target, 0, names, tracking, picked, colors, nj)
    if nj > 1:
        _joint_panel(axes[0, 1], t, x, target, 1, names, tracking, picked, colors, nj)

    # Tip deflection of each flexible link: (0, 1) for a one-joint arm, else (1, 1).
    ax_defl = axes[0, 1] if nj == 1 else axes[1, 1]
    if flexible:
        styles = ["-", "--", ":", "-."]
        for c, i in zip(colors, picked, strict=True):
            for k, (link, w, _) in enumerate(deflections[int(i)]):
                ax_defl.plot(t, 1e3 * w, styles[k % 4], color=c, lw=0.8,
                             label=f"link {link + 1}" if i == picked[0] else None)  # fmt: skip
        ax_defl.set(xlabel="t (s)", ylabel="tip deflection w(L) (mm)",
                    title="tip deflection off the undeformed link")  # fmt: skip
        if len(deflections[int(picked[0])]) > 1:
            ax_defl.legend(fontsize=8)
    elif nj == 1:
        axes[0, 1].set_axis_off()

    # Every input: one line style per input, colour per rollout.
    ax = axes[0, 2]
    nu = u.shape[2]
    styles = ["-", "--", ":", "-."]
    inputs = meta_model.get("input_names") or input_names_of(metadata, nu)
    for c, i in zip(colors, picked, strict=True):
        for j in range(nu):
            ax.plot(t, u[i, :, j], styles[j % 4], color=c, lw=0.8,
                    label=inputs[j] if i == picked[0] else None)  # fmt: skip
    unit = meta_model.get("input_unit", "N m")
    ax.set(xlabel="t (s)", ylabel=f"input ({unit})", title=f"inputs ({nu})")
    if nu > 1:
        ax.legend(fontsize=8)
    elif nu == 0:
        ax.text(0.5, 0.5, "no inputs", transform=ax.transAxes, ha="center")

    # Phase portraits.
    portraits = [(axes[1, 0], 0)] + ([(axes[1, 1], 1)] if nj > 1 and not flexible else [])
    for ax, j in portraits:
        err = mx.angle_error(x, target, nj)
        for c, i in zip(colors, picked, strict=True):
            px, py = _break_wraps(err[i, :, j], x[i, :, nq + j] - target[nq + j],
                                  angle=err[i, :, j])  # fmt: skip
            ax.plot(px, py, color=c, lw=0.8)
        ax.set(xlabel=f"{names[j]} error (rad)", ylabel=f"{names[nq + j]} error (rad/s)",
               title=f"phase portrait, joint {j + 1}")  # fmt: skip
    if nj == 1 and not flexible:
        axes[1, 1].set_axis_off()
    elif nj == 1:
        for c, i in zip(colors, picked, strict=True):
            _, w, wd = deflections[int(i)][0]
            axes[1, 1].plot(1e3 * w, 1e3 * wd, color=c, lw=0.8)
        axes[1, 1].set(xlabel="tip deflection w(L) (mm)", ylabel="dw(L)/dt (mm/s)",
                       title="phase portrait, tip deflection")  # fmt: skip

    ax = axes[1, 2]
    for c, i in zip(colors, picked, strict=True):
        tip = arm_points(models[int(i)], x[i])[:, -1]
        ax.plot(tip[:, 0], tip[:, 1], color=c, lw=0.8)
        ax.plot(tip[0, 0], tip[0, 1], "o", color=c, ms=3)
    ax.set(xlabel="tip x (m)", ylabel="tip y (m)", title="tip trajectories (o: start)")
    ax.set_aspect("equal", adjustable="datalim")
    if sv is not None:
        fig.colorbar(ScalarMappable(norm, cmap), ax=axes[:2, 2], label=sweep["parameter"],
                     shrink=0.6)  # fmt: skip
    for a in axes[:2].ravel():
        a.grid(alpha=0.3)

    suffix = ""
    if "metric_success" in arrays:
        ok = arrays["metric_success"].astype(bool)
        suffix = f"; success {ok.mean():.0%}"
    if batch:
        _distributions(axes[2], arrays, metadata, target, names, nj, sv, n)
    lines = f" (lines: {len(picked)} of {n})" if batch else ""
    fig.suptitle(_title(metadata, n) + suffix + lines)
    return _save(fig, path)


def _distributions(
    axes: Any,
    arrays: Mapping[str, np.ndarray],
    metadata: Mapping[str, Any],
    target: np.ndarray,
    names: Sequence[str],
    nj: int,
    sv: Any,
    n: int,
) -> None:
    """Histograms of two metrics (energy drift first for passive runs, metrics that vary
    across the batch before constant ones) and the success map."""
    order = (("energy_drift",) if metadata.get("passive") else ()) + HIST_ORDER
    available = [k for k in dict.fromkeys(order) if f"metric_{k}" in arrays
                 and np.isfinite(arrays[f"metric_{k}"]).any()]  # fmt: skip
    available.sort(
        key=lambda k: np.ptp(arrays[f"metric_{k}"][np.isfinite(arrays[f"metric_{k}"])]) == 0
    )
    for ax, name in zip(axes[:2], available[:2], strict=False):
        v = arrays[f"metric_{name}"]
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(30, max(5, v.size // 3)), color="tab:blue", alpha=0.8)
        unit = mx.units(metadata["model"].get("input_unit", "N m")).get(name, "")
        ax.set(xlabel=f"{name} ({unit})" if unit else name, ylabel="rollouts",
               title=f"{name}: median {np.median(v):.3g} ({v.size} of {n})")  # fmt: skip
    for ax in axes[len(available[:2]) : 2]:
        ax.set_axis_off()
    ax = axes[2]
    if "metric_success" not in arrays or "x0" not in arrays:
        ax.set_axis_off()
        return
    ok = arrays["metric_success"].astype(bool)
    x0 = arrays["x0"] - target
    x0[:, :nj] = wrap_angle(x0[:, :nj])
    sweep = metadata.get("sweep")
    if sv is not None:
        px, py, xl, yl = sv, x0[:, 0], sweep["parameter"], f"initial {names[0]} error (rad)"
    else:
        jy = 1 if x0.shape[1] > 1 else 0
        px, py = x0[:, 0], x0[:, jy]
        xl, yl = f"initial {names[0]} error (rad)", f"initial {names[jy]} error"
    ax.scatter(px[ok], py[ok], s=14, c="tab:green", label=f"success ({ok.sum()})")
    ax.scatter(px[~ok], py[~ok], s=14, c="tab:red", marker="x",
               label=f"failure ({(~ok).sum()})")  # fmt: skip
    ax.set(xlabel=xl, ylabel=yl, title="success map")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)


def frame_indices(t: np.ndarray, fps: int, max_frames: int | None) -> tuple[np.ndarray, float]:
    """Record indices of the frames (equally spaced records) and the playback speed-up over
    real time. Real time by default: one frame per `1 / fps` s of simulated time (fewer if
    the records are sparser); `max_frames` below that spreads the frames over the run, which
    then plays faster."""
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    count = int(np.floor(duration * fps + 1e-9)) + 1
    if max_frames is not None:
        count = min(count, max_frames)
    count = max(1, min(count, t.size))
    frames = np.unique(np.linspace(0, t.size - 1, count).round().astype(int))
    played = (frames.size - 1) / fps
    speedup = duration / played if played > 0 else 1.0
    return frames, speedup


def animate(
    arrays: Mapping[str, np.ndarray],
    metadata: Mapping[str, Any],
    path: Path,
    indices: Sequence[int],
    fps: int = 20,
    max_frames: int | None = None,
) -> tuple[Path, int]:
    """A GIF of the arm(s) `indices` moving (PillowWriter), in real time unless `max_frames`
    caps the frame count (the title then says the speed-up); returns the path and the frame
    count. Rollouts drawn together get distinct colours, line styles and widths (the first
    widest), so overlapping arms stay visible. Written to a temporary file next to `path`,
    then renamed."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    t, x = arrays["t"], arrays["x"]
    frames, speedup = frame_indices(t, fps, max_frames)
    models = [model_of(metadata, arrays, i) for i in indices]
    ks = [points_per_link(m) for m in models]
    arms = [arm_points(m, x[i][frames], k) for m, i, k in zip(models, indices, ks, strict=True)]
    # Reach: the longest polyline drawn (flexible links are drawn at their arc length).
    reach = max(float(np.nanmax(np.linalg.norm(np.diff(a[0], axis=0), axis=1).sum()))
                for a in arms)  # fmt: skip
    reach = reach if np.isfinite(reach) and reach > 0 else 1.0
    # A fixed layout: a layout engine would rerun for every frame (most of the time spent).
    fig, ax = plt.subplots(figsize=(5, 5))
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.86)
    ax.set(xlim=(-1.1 * reach, 1.1 * reach), ylim=(-1.1 * reach, 1.1 * reach),
           xlabel="x (m)", ylabel="y (m)")  # fmt: skip
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    colors = plt.get_cmap("tab10")(np.arange(len(indices)) % 10)
    styles = ["-", "--", "-.", ":"]
    sweep = metadata.get("sweep")

    def label_of(i: int) -> str:
        if sweep and "sweep_values" in arrays:
            return f"rollout {i} ({sweep['parameter']} = {arrays['sweep_values'][i]:.4g})"
        return f"rollout {i}"

    count = len(indices)
    widths = np.linspace(5.0, 1.5, count) if count > 1 else [3.0]
    # Markers at the joints and the tip only (a flexible link is drawn through many points).
    lines = [
        ax.plot(
            [],
            [],
            styles[n % 4],
            marker="o",
            lw=widths[n],
            ms=5,
            color=c,
            alpha=0.85,
            label=label_of(i),
            markevery=joint_points(m.n_joints, k),
        )[0]
        for n, (c, i, m, k) in enumerate(zip(colors, indices, models, ks, strict=True))
    ]
    traces = [ax.plot([], [], "-", lw=0.8, alpha=0.6, color=c)[0] for c in colors]
    ax.plot([0], [0], "ks", ms=8)
    label = ax.set_title("")
    if count <= 8:
        ax.legend(loc="lower left", fontsize=7)
    model = metadata["model"]
    title = model["kind"] + (f".{model['preset']}" if model.get("preset") else "")
    title += f", {(metadata.get('controller') or {}).get('kind', 'unknown')}"
    speed = "real time" if abs(speedup - 1.0) < 0.05 else f"{speedup:.3g}x real time"

    def draw(k: int) -> list[Any]:
        for line, trace, pts in zip(lines, traces, arms, strict=True):
            line.set_data(pts[k, :, 0], pts[k, :, 1])
            trace.set_data(pts[: k + 1, -1, 0], pts[: k + 1, -1, 1])
        label.set_text(f"{title}\nt = {t[frames[k]]:.2f} s ({speed})")
        return [*lines, *traces, label]

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".gif", dir=folder)
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return path, len(frames)
