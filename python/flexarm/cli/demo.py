"""`flexarm demo`: the built-in example. A batch of the seed text's Acrobot, perturbed around
the upright and balanced by an LQR gain computed with python-control on the exact
linearization; prints a summary (with the thread count and the CPU features of the build the
speed figure comes from), writes `demo.npz` and `demo.png` to the output folder.

`demo.npz` is a results file like `flexarm rollout`'s (`flexarm plot`, `animate`, `analyze`
and `fa.load` read it). The run records every 2 ms step for its metrics; the file keeps what
the figures need: every rollout's final state, status and settling time, and the trajectories
every `KEEP_EVERY`-th record (50 ms, real time for a 20 frames/s animation): about 4 MB
instead of the 94 MB of every step."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import flexarm as fa

from .. import _flexpy
from .._io import atomic_write, save_npz
from ..results import model_metadata
from .errors import UsageError

# Records kept in demo.npz: every 25th 2 ms step (50 ms).
KEEP_EVERY = 25


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="balance a batch of seed-Acrobot rollouts with LQR")
    p.add_argument("-o", "--out", default="flexarm-out", help="output folder (created)")
    p.add_argument("-n", "--rollouts", type=int, default=1024, help="batch size")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial perturbations")
    p.add_argument("--threads", type=int, default=None, help="worker threads (default: all)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.set_defaults(run=run)


def settling_time(t: np.ndarray, err: np.ndarray, tol: float) -> np.ndarray:
    """First time after which `err (N, T)` stays below `tol` (s); NaN if it never does
    (a NaN record, after a failure, is never below `tol`)."""
    above = ~(err < tol)  # NaN (a failed rollout) counts as outside the band
    # Index of the last sample above tol, per rollout.
    last_above = np.where(
        above.any(axis=1), above.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1), -1
    )
    out = np.full(err.shape[0], np.nan)
    settled = last_above < err.shape[1] - 1
    out[settled] = t[last_above[settled] + 1]
    return out


def run(args: argparse.Namespace) -> int:

    if args.rollouts < 1:
        raise UsageError(f"--rollouts = {args.rollouts}: expected an integer >= 1")
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    acrobot = fa.Acrobot.seed()
    x_up = acrobot.upright()
    K = fa.lqr(acrobot, x_up, Q=np.eye(4), R=np.eye(1))
    rng = np.random.default_rng(args.seed)
    n = args.rollouts
    # +-0.05 rad and +-0.1 rad/s: inside the LQR region of attraction (at +-0.1 rad about 9 % of
    # rollouts fall and wind round to another upright).
    x0 = x_up + np.hstack([rng.uniform(-0.05, 0.05, (n, 2)), rng.uniform(-0.1, 0.1, (n, 2))])
    dt, steps = 0.002, 2500
    controller = fa.controllers.StateFeedback(K, x_ref=x_up)

    start = time.perf_counter()
    res = fa.rollout(acrobot, controller, x0, dt=dt, steps=steps, threads=args.threads)
    wall = time.perf_counter() - start

    err = np.linalg.norm(res.x[:, :, :2] - x_up[:2], axis=2)
    final_err = np.linalg.norm(res.x_final - x_up, axis=1)
    converged = res.ok & (final_err < 1e-3)
    settle = settling_time(res.t, err, 1e-2)
    peak_u = np.abs(res.u).max(axis=(1, 2))

    print(
        "flexarm demo: seed Acrobot (m1 = m2 = 8 kg, l1 = 0.5 m, l2 = 1 m, g = 10) at the upright"
    )
    print(f"  LQR (Q = I, R = 1) gain K = {np.array2string(K.ravel(), precision=1)}")
    print(
        f"  {n} rollouts, RK4, dt = {dt} s, {steps} steps ({steps * dt:.1f} s), every step "
        f"recorded for the metrics (the file keeps every {KEEP_EVERY}th)"
    )
    print(f"  status: {res.summary()}")
    print(f"  converged (|x - x_up| < 1e-3 at 5 s): {converged.sum()} / {n}")
    med, worst = np.nanmedian(settle), np.nanmax(settle)
    print(f"  settling time to 0.01 rad: median {med:.2f} s, max {worst:.2f} s")
    print(f"  peak |tau|: median {np.median(peak_u):.0f} N m, max {peak_u.max():.0f} N m")
    threads = args.threads if args.threads is not None else (os.cpu_count() or 1)
    info = _flexpy.build_info()
    cpu = "+".join(info["cpu_features"]) or "baseline"
    print(f"  wall time {wall:.3f} s: {n * steps / wall / 1e6:.1f} million steps/s on {threads} "
          f"thread(s), build for {info['arch']} ({cpu})")  # fmt: skip

    model = model_metadata(acrobot)
    model["preset"] = "seed"
    metadata = {
        "command": "demo",
        "model": model,
        "controller": {
            "kind": "state_feedback",
            "K": K.tolist(),
            "x_ref": x_up.tolist(),
            "lqr": {"Q": np.eye(4).tolist(), "R": [[1.0]]},
        },  # fmt: skip
        "target": x_up.tolist(),
        "rollout": {"dt": dt, "steps": steps, "integrator": "rk4", "record_every": KEEP_EVERY},
        "kept": f"every {KEEP_EVERY}th record of a run recording every step",
        "seeds": {"initial": args.seed},
        "n_rollouts": n,
        "versions": {"flexarm": fa.__version__, "numpy": np.__version__},
    }
    keep = slice(None, None, KEEP_EVERY)
    npz = save_npz(
        out_dir / "demo.npz", metadata,
        t=res.t[keep], x=res.x[:, keep], u=res.u[:, keep], x_final=res.x_final,
        status=res.status.astype("U16"), fail_step=res.fail_step, x0=x0, target=x_up,
        metric_settling_time=settle, metric_success=converged,
        metric_peak_torque=peak_u,
    )  # fmt: skip
    print(f"  wrote {npz}")
    if not args.no_plot:
        png = plot(res, x_up, out_dir / "demo.png")
        print(f"  wrote {png}")
    return 0 if converged.all() else 1


def plot(res: fa.RolloutResult, x_up: np.ndarray, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    shown = min(16, res.n_rollouts)
    for i in range(shown):
        axes[0].plot(res.t, res.x[i, :, 0] - x_up[0], lw=0.8)
        axes[1].plot(res.t, res.x[i, :, 1], lw=0.8)
        axes[2].plot(res.t, res.u[i, :, 0], lw=0.8)
    axes[0].set_ylabel(r"$\theta_1 - \pi$ (rad)")
    axes[1].set_ylabel(r"$\theta_2$ (rad)")
    axes[2].set_ylabel(r"$\tau$ (N m)")
    axes[2].set_xlabel("t (s)")
    axes[0].set_title(f"Seed Acrobot balanced by LQR: {shown} of {res.n_rollouts} rollouts")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()

    def write(handle):  # type: ignore[no-untyped-def]
        fig.savefig(handle, format="png", dpi=110)

    atomic_write(path, write)
    plt.close(fig)
    return path
