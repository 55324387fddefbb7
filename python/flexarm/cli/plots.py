"""Figures from a results file alone (arrays + metadata): an overview figure and an animation.

The arm is drawn from the stored joint angles with the link geometry in the metadata
(`metadata["model"]["geometry"]["links"]`, per rollout when a sweep changes a length). Each
link kind has a drawer in `LINK_DRAWERS`: `drawer(link, base, angle, q_link) -> (points, tip,
tip_angle)` with `points (P, 2)` along the link from its base (m), the tip position and the
absolute angle of the tip tangent (rad, from the downward vertical). Rigid links are straight
segments; a flexible link is drawn deformed, `w(s) = sum_j phi_j(s) delta_j` along the beam
from its modal coordinates `q_link` and the mode shapes stored in the geometry. Matplotlib
runs on the Agg backend.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write
from ..angles import wrap_angle
from . import metrics as mx

Drawer = Callable[
    [Mapping[str, Any], np.ndarray, np.ndarray, np.ndarray],
    tuple[np.ndarray, np.ndarray, np.ndarray],
]


def _rigid(
    link: Mapping[str, Any], base: np.ndarray, angle: np.ndarray, q_link: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A straight link of `link["length"]` (m). `base (T, 2)`, `angle (T,)` absolute (rad
    from -y, counterclockwise): returns points `(T, 2, 2)`, tip `(T, 2)`, tip angle `(T,)`."""
    d = np.stack([np.sin(angle), -np.cos(angle)], axis=-1)
    tip = base + link["length"] * d
    return np.stack([base, tip], axis=1), tip, angle


def _flexible(
    link: Mapping[str, Any], base: np.ndarray, angle: np.ndarray, q_link: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A deflected beam: `w(s) = sum_j phi_j(s) delta_j` at the sampled stations `link["s"]`
    (m), drawn as `base + s e_x + w(s) e_y` with `e_x = (sin a, -cos a)` along the undeformed
    link and `e_y` its counterclockwise normal; the tip tangent turns by `w'(L)`."""
    s = np.asarray(link["s"])
    phi = np.asarray(link["phi"]).reshape(s.size, -1)
    w = q_link @ phi.T  # (T, stations)
    ex = np.stack([np.sin(angle), -np.cos(angle)], axis=-1)
    ey = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    points = base[:, None, :] + s[None, :, None] * ex[:, None, :] + w[..., None] * ey[:, None, :]
    slope = q_link @ np.asarray(link["tip_slope"])
    return points, points[:, -1], angle + slope


LINK_DRAWERS: dict[str, Drawer] = {"rigid": _rigid, "flexible": _flexible}


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def links_of(metadata: Mapping[str, Any], arrays: Mapping[str, np.ndarray], i: int) -> list[dict]:
    """The links of rollout `i` (the sweep's value substituted when it changes the geometry)."""
    from .spec import MODELS

    model = metadata["model"]
    params = dict(model["params"])
    sweep = metadata.get("sweep")
    if sweep and "sweep_values" in arrays:
        params[sweep["parameter"]] = float(arrays["sweep_values"][i])
    return MODELS[model["kind"]].geometry(params)["links"]


def arm_points(links: Sequence[Mapping[str, Any]], x: np.ndarray, n_joints: int) -> np.ndarray:
    """Polyline of the arm for states `x (T, nx)`: `(T, P, 2)` points from the base (at the
    origin) to the tip (m). Joint `i`'s angle is relative to link `i - 1`'s tip tangent."""
    t_count = x.shape[0]
    base = np.zeros((t_count, 2))
    angle = np.zeros(t_count)
    pieces = [base[:, None, :]]
    mode = n_joints  # modal coordinates follow the joint angles, link by link
    for i, link in enumerate(links):
        angle = angle + x[:, i]
        modes = int(link.get("modes", 0))
        q_link = x[:, mode : mode + modes]
        mode += modes
        points, base, angle = LINK_DRAWERS[link["kind"]](link, base, angle, q_link)
        pieces.append(points[:, 1:])
    return np.concatenate(pieces, axis=1)


def joint_points(links: Sequence[Mapping[str, Any]]) -> list[int]:
    """Indices of the joints and the tip in `arm_points`' polyline."""
    idx = [0]
    for link in links:
        idx.append(idx[-1] + (len(link["s"]) - 1 if link["kind"] == "flexible" else 1))
    return idx


def tip_trajectory(metadata: Mapping[str, Any], arrays: Mapping[str, np.ndarray], i: int):
    """`(T, 2)` tip positions of rollout `i` (m)."""
    n_joints = metadata["model"]["n_joints"]
    return arm_points(links_of(metadata, arrays, i), arrays["x"][i], n_joints)[:, -1]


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


def overview(arrays: Mapping[str, np.ndarray], metadata: Mapping[str, Any], path: Path,
             shown: int = 16) -> Path:  # fmt: skip
    """Time histories (wrapped joint-angle errors, input 1), phase portraits of joints 1 and 2,
    tip trajectories (rows 1-2, `shown` rollouts, coloured by the swept parameter if any),
    histograms of two metrics and a success map: each rollout's initial offsets (or swept
    value and initial offset) coloured by success (row 3)."""
    plt = _pyplot()
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    t, x, u = arrays["t"], arrays["x"], arrays["u"]
    target = np.asarray(arrays["target"])
    model = metadata["model"]
    nq, nj = model["nq"], model["n_joints"]
    # The second channel: joint 2, else the first modal coordinate (a one-link flexible arm),
    # else none (a single rigid link).
    j2 = 1 if nj > 1 else (nj if nq > nj else None)
    names = model["state_names"]
    n = x.shape[0]
    picked = np.unique(np.linspace(0, n - 1, min(shown, n)).round().astype(int))
    cmap = plt.get_cmap("viridis")
    colors = cmap(np.linspace(0.0, 0.9, len(picked)))
    sweep = metadata.get("sweep")
    sv = arrays.get("sweep_values") if sweep else None
    if sv is not None:
        norm = Normalize(sv.min(), sv.max() if sv.max() > sv.min() else sv.min() + 1.0)
        colors = cmap(norm(sv[picked]))

    fig, axes = plt.subplots(3, 3, figsize=(13, 10), layout="constrained")
    err = mx.angle_error(x, target, nj)
    for c, i in zip(colors, picked, strict=True):
        for k, j in ((0, 0), (1, j2)):
            if j is None:
                continue
            if j < nj:
                axes[0, k].plot(t, *_break_wraps(err[i, :, j], angle=err[i, :, j]), color=c,
                                lw=0.8)  # fmt: skip
                px, py = _break_wraps(err[i, :, j], x[i, :, nq + j] - target[nq + j],
                                      angle=err[i, :, j])  # fmt: skip
            else:
                axes[0, k].plot(t, x[i, :, j], color=c, lw=0.8)
                px, py = x[i, :, j], x[i, :, nq + j]
            axes[1, k].plot(px, py, color=c, lw=0.8)
        axes[0, 2].plot(t, u[i, :, 0] if u.shape[2] else np.zeros_like(t), color=c, lw=0.8)
        tip = tip_trajectory(metadata, arrays, i)
        axes[1, 2].plot(tip[:, 0], tip[:, 1], color=c, lw=0.8)
        axes[1, 2].plot(tip[0, 0], tip[0, 1], "o", color=c, ms=3)
    axes[0, 2].set(xlabel="t (s)", ylabel="input 1 (N m)")
    for k, j in ((0, 0), (1, j2)):
        if j is None:
            axes[0, k].set_axis_off()
            axes[1, k].set_axis_off()
        elif j < nj:
            axes[0, k].set(xlabel="t (s)", ylabel=f"wrapped {names[j]} error (rad)")
            axes[1, k].set(xlabel=f"{names[j]} error (rad)",
                           ylabel=f"{names[nq + j]} error (rad/s)",
                           title=f"phase portrait, joint {j + 1}")  # fmt: skip
        else:
            axes[0, k].set(xlabel="t (s)", ylabel=f"{names[j]}, first modal coordinate (m)")
            axes[1, k].set(xlabel=f"{names[j]} (m)", ylabel=f"{names[nq + j]} (m/s)",
                           title="phase portrait, first mode")  # fmt: skip
    axes[1, 2].set(xlabel="tip x (m)", ylabel="tip y (m)", title="tip trajectories (o: start)")
    axes[1, 2].set_aspect("equal", adjustable="datalim")
    if sv is not None:
        fig.colorbar(ScalarMappable(norm, cmap), ax=axes[:2, 2], label=sweep["parameter"],
                     shrink=0.6)  # fmt: skip

    # Histograms: metrics with a finite value, energy drift first for passive runs, and
    # metrics that vary across the batch before constant ones (a zero torque, say).
    order = (("energy_drift",) if metadata.get("passive") else ()) + HIST_ORDER
    available = [k for k in dict.fromkeys(order) if f"metric_{k}" in arrays
                 and np.isfinite(arrays[f"metric_{k}"]).any()]  # fmt: skip
    available.sort(
        key=lambda k: np.ptp(arrays[f"metric_{k}"][np.isfinite(arrays[f"metric_{k}"])]) == 0
    )
    for ax, name in zip(axes[2, :2], available[:2], strict=False):
        v = arrays[f"metric_{name}"]
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(30, max(5, v.size // 3)), color="tab:blue", alpha=0.8)
        unit = mx.UNITS.get(name, "")
        ax.set(xlabel=f"{name} ({unit})" if unit else name, ylabel="rollouts",
               title=f"{name}: median {np.median(v):.3g} ({v.size} of {n})")  # fmt: skip
    for ax in axes[2, len(available[:2]) : 2]:
        ax.set_axis_off()
    ax = axes[2, 2]
    if "metric_success" in arrays:
        ok = arrays["metric_success"].astype(bool)
        x0 = arrays["x0"] - target
        x0[:, :nj] = wrap_angle(x0[:, :nj])
        if sv is not None:
            px, py, xl, yl = sv, x0[:, 0], sweep["parameter"], f"initial {names[0]} error (rad)"
        else:
            jy = 0 if j2 is None else j2
            px, py = x0[:, 0], x0[:, jy]
            xl, yl = f"initial {names[0]} error (rad)", f"initial {names[jy]} error"
        ax.scatter(px[ok], py[ok], s=14, c="tab:green", label=f"success ({ok.sum()})")
        ax.scatter(px[~ok], py[~ok], s=14, c="tab:red", marker="x",
                   label=f"failure ({(~ok).sum()})")  # fmt: skip
        ax.set(xlabel=xl, ylabel=yl, title="success map")
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
        suffix = f"; success {ok.mean():.0%}"
    else:
        ax.set_axis_off()
        suffix = ""
    for ax in axes[:2].ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(_title(metadata, n) + suffix + f" (lines: {len(picked)} of {n})")
    return _save(fig, path)


def animate(
    arrays: Mapping[str, np.ndarray],
    metadata: Mapping[str, Any],
    path: Path,
    indices: Sequence[int],
    fps: int = 20,
    max_frames: int = 100,
) -> tuple[Path, int]:
    """A GIF of the arm(s) `indices` moving (PillowWriter), at most `max_frames` frames spread
    over the run; returns the path and the frame count. Written to a temporary file next to
    `path`, then renamed."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    t, x = arrays["t"], arrays["x"]
    nj = metadata["model"]["n_joints"]
    frames = np.unique(np.linspace(0, t.size - 1, min(max_frames, t.size)).round().astype(int))
    arms = [arm_points(links_of(metadata, arrays, i), x[i], nj) for i in indices]
    reach = max(sum(link["length"] for link in links_of(metadata, arrays, i)) for i in indices)
    # A fixed layout: a layout engine would rerun for every frame (most of the time spent).
    fig, ax = plt.subplots(figsize=(5, 5))
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.88)
    ax.set(xlim=(-1.1 * reach, 1.1 * reach), ylim=(-1.1 * reach, 1.1 * reach),
           xlabel="x (m)", ylabel="y (m)")  # fmt: skip
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    colors = plt.get_cmap("tab10")(np.arange(len(indices)) % 10)
    sweep = metadata.get("sweep")

    def label_of(i: int) -> str:
        if sweep and "sweep_values" in arrays:
            return f"rollout {i} ({sweep['parameter']} = {arrays['sweep_values'][i]:.4g})"
        return f"rollout {i}"

    # Markers at the joints and the tip only (a flexible link is drawn through many stations).
    lines = [ax.plot([], [], "-o", lw=3, ms=5, color=c, label=label_of(i),
                     markevery=joint_points(links_of(metadata, arrays, i)))[0]
             for c, i in zip(colors, indices, strict=True)]  # fmt: skip
    traces = [ax.plot([], [], "-", lw=0.8, alpha=0.6, color=c)[0] for c in colors]
    ax.plot([0], [0], "ks", ms=8)
    label = ax.set_title("")
    if len(indices) <= 8:
        ax.legend(loc="lower left", fontsize=7)
    model = metadata["model"]
    title = model["kind"] + (f".{model['preset']}" if model.get("preset") else "")
    title += f", {metadata['controller']['kind']}"

    def draw(k: int) -> list[Any]:
        f = frames[k]
        for line, trace, pts in zip(lines, traces, arms, strict=True):
            line.set_data(pts[f, :, 0], pts[f, :, 1])
            trace.set_data(pts[: f + 1, -1, 0], pts[: f + 1, -1, 1])
        label.set_text(f"{title}\nt = {t[f]:.2f} s")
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
