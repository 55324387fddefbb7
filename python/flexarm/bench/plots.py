"""The comparison's figures: metric distributions side by side, example trajectories."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..cli import metrics as M
from .task import Evaluation, Task


def plot_metrics(
    table: dict[str, list[Any]], metric_names: list[str], path: Path, title: str
) -> None:
    """One panel per metric (and the cost): per controller, the untuned start and the tuned
    controllers (all seeds pooled) as box plots of the evaluation rollouts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [*metric_names, "cost"]
    controllers = list(dict.fromkeys(table["controller"]))
    ctrl = np.asarray(table["controller"])
    stage = np.asarray(table["stage"])
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, m in zip(axes.flat, names, strict=False):
        values = np.asarray(table[m], dtype=np.float64)
        data, labels, colors = [], [], []
        for c in controllers:
            for s, color in (("untuned", "0.75"), ("tuned", "C0")):
                v = values[(ctrl == c) & (stage == s)]
                data.append(v[np.isfinite(v)])
                labels.append(f"{c}\n{s}")
                colors.append(color)
        parts = ax.boxplot(data, patch_artist=True, showfliers=True, whis=(5, 95))
        for patch, color in zip(parts["boxes"], colors, strict=True):
            patch.set_facecolor(color)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7, rotation=45, ha="right")
        unit = M.UNITS.get(m, "")
        ax.set_title(f"{m} ({unit})" if unit else m, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    fig.suptitle(f"{title}: evaluation set (boxes 25-75 %, whiskers 5-95 %)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _signal(task: Task, ev: Evaluation) -> tuple[np.ndarray, str]:
    res = ev.result
    names = list(res.output_names)
    if "tip_angle[0]" in names:
        return res.y[..., names.index("tip_angle[0]")], "tip angle (rad)"
    err = M.angle_error_norm(res.x, task.x_ref, task.nominal.n_joints)
    return err, "max joint-angle error (rad)"


def plot_trajectories(task: Task, evals: dict[tuple[str, int], Evaluation], path: Path) -> None:
    """Each tuned controller (the seed with the median evaluation cost) on evaluation plant 0:
    the task's performance signal (tip angle, or joint-angle error) and the torque."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    by_ctrl: dict[str, list[tuple[int, Evaluation]]] = {}
    for (name, seed), ev in evals.items():
        by_ctrl.setdefault(name, []).append((seed, ev))
    for name, runs in by_ctrl.items():
        costs = [float(np.median(ev.cost)) for _, ev in runs]
        seed, ev = runs[int(np.argsort(costs)[len(costs) // 2])]
        sig, label = _signal(task, ev)
        t = ev.result.t
        ax1.plot(t, sig[0], label=f"{name} (seed {seed})")
        ax2.plot(t, ev.result.u[0, :, 0], label=name)
    if task.name == "flexible_tip_tracking":
        from .tasks import tip_reference

        t = next(iter(evals.values())).result.t
        ax1.plot(t, tip_reference(t), "k--", lw=1, label="reference")
    elif label.startswith("tip angle"):
        ax1.axhline(task.x_ref[0], color="k", ls="--", lw=1, label="target")
    ax1.set_ylabel(label)
    ax2.set_ylabel("u[0] (N m)")
    ax2.set_xlabel("t (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    ax1.set_title(f"{task.label}: tuned controllers on evaluation plant 0", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


__all__ = ["plot_metrics", "plot_trajectories"]
