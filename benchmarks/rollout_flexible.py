"""Batch rollout speed of the flexible models (not a test: timings are never asserted).

Models: the single flexible link of docs/design.md (L = 1 m, rho = 1 kg/m, EI = 10 N m^2, hub
0.1 kg m^2, tip 0.1 kg, clamped-mass modes, 1 % modal damping) with 1, 2, 3, 4, 6 and 8 modes,
a two-link flexible chain (2 modes per link, gravity), and a stiff link (EI = 1000 N m^2,
3 and 6 modes: highest mode ~3e3 and ~9e3 rad/s). Batch N = 1024 from random initial
hub angles, 1 s of simulated time under a PD hub law, final states only (`record_every=0`, so
memory traffic does not enter), all cores.

* `rk4` at a stable step: `dt = min(2 ms, 2.5 / omega_max)` (RK4's limit on the imaginary axis
  is 2.83), `omega_max` the highest frequency of the linearization at rest;
* `rosenbrock` (RODAS3) at the control rate, `dt = 2 ms`, whatever the modes.

Prints steps/s (sample intervals of one rollout x N per wall second), the cost ratio of a
RODAS3 step to an RK4 step, the wall time of one simulated second of the whole batch, and a
least-squares fit `cost ~ n_modes^p` for each method: the per-step cost exponent and, for RK4,
the per-simulated-second exponent (which includes the step shrinking with the highest mode,
omega_max ~ n^2). The 2 cores are shared: expect +-30 % between runs.

Usage: python benchmarks/rollout_flexible.py [--repeat R] [--batch N] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexarm as fa

T_END, DT_CONTROL = 1.0, 0.002


def single_link(modes: int, ei: float = 10.0) -> fa.FlexibleLink:
    return fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=ei, hub_inertia=0.1, tip_mass=0.1,
        modes=modes, damping_ratio=0.01,
    )  # fmt: skip


def two_link_chain() -> fa.PlanarChain:
    return fa.PlanarChain(
        [fa.Link.flexible(1.0, 1.0, 10.0, modes=2, damping_ratio=0.01, joint_inertia=0.1),
         fa.Link.flexible(0.8, 0.8, 6.0, modes=2, damping_ratio=0.01, tip_mass=0.1)],
        gravity=(0.0, -9.81),
    )  # fmt: skip


def pd(model: fa.Model) -> fa.controllers.StateFeedback:
    """Hub PD towards 0.5 rad on every joint: `u = -K (x - x_ref)`."""
    gain = np.zeros((model.nu, model.nx))
    for i in range(model.nu):
        gain[i, i], gain[i, model.nq + i] = 2.0, 0.5
    x_ref = np.zeros(model.nx)
    x_ref[: model.n_joints] = 0.5
    return fa.controllers.StateFeedback(gain, x_ref=x_ref)


def timed(model: fa.Model, integrator: str, dt: float, n: int, repeat: int) -> float:
    """Best wall time (s) of one batch over `T_END`."""
    rng = np.random.default_rng(0)
    x0 = np.zeros((n, model.nx))
    x0[:, 0] = rng.uniform(-0.3, 0.3, n)
    steps = round(T_END / dt)
    ctrl = pd(model)
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=dt, steps=steps, integrator=integrator,
                         record_every=0)  # fmt: skip
        best = min(best, time.perf_counter() - start)
        if not res.ok.all():
            raise RuntimeError(f"{integrator} at dt={dt}: {res.summary()}")
    return best


def fit_exponent(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--quick", action="store_true", help="batch 64, one repeat")
    args = ap.parse_args()
    n, repeat = (64, 1) if args.quick else (args.batch, args.repeat)
    print(f"batch N = {n}, {T_END:g} s simulated, cores = {os.cpu_count()}, best of {repeat}\n")
    cases: list[tuple[str, fa.Model, int]] = [
        (f"link, {m} mode{'s' if m > 1 else ''}", single_link(m), m) for m in (1, 2, 3, 4, 6, 8)
    ]
    cases.append(("2-link chain, 2+2 modes", two_link_chain(), 4))
    # Stiff links: the highest mode far above the control rate, where RK4's step must shrink.
    cases += [(f"stiff link EI=1e3, {m} modes", single_link(m, 1e3), m) for m in (3, 6)]
    header = (
        f"{'model':<28}{'nx':>4}{'w_max rad/s':>13}{'rk4 dt ms':>11}{'rk4 steps/s':>14}"
        f"{'ros steps/s':>14}{'ros/rk4':>9}{'rk4 s/sim-s':>13}{'ros s/sim-s':>13}"
    )
    print(header)
    print("-" * len(header))
    fit: dict[str, list[float]] = {"modes": [], "rk4_step": [], "ros_step": [], "rk4_sim": []}
    ratios: list[float] = []
    for name, model, modes in cases:
        w_max = float(model.natural_frequencies().max())
        dt_rk4 = min(DT_CONTROL, 2.5 / w_max)
        dt_rk4 = T_END / np.ceil(T_END / dt_rk4)
        t_rk4 = timed(model, "rk4", dt_rk4, n, repeat)
        t_ros = timed(model, "rosenbrock", DT_CONTROL, n, repeat)
        sps_rk4 = n * round(T_END / dt_rk4) / t_rk4
        sps_ros = n * round(T_END / DT_CONTROL) / t_ros
        print(
            f"{name:<28}{model.nx:>4}{w_max:>13.0f}{1e3 * dt_rk4:>11.3f}{sps_rk4:>14.3g}"
            f"{sps_ros:>14.3g}{sps_rk4 / sps_ros:>9.1f}{t_rk4 / T_END:>13.4f}"
            f"{t_ros / T_END:>13.4f}"
        )
        ratios.append(sps_rk4 / sps_ros)
        if name.startswith("link"):
            fit["modes"].append(modes)
            fit["rk4_step"].append(1 / sps_rk4)
            fit["ros_step"].append(1 / sps_ros)
            fit["rk4_sim"].append(t_rk4)
    print()
    print("single link, least-squares fit cost ~ n_modes^p over n = 1..8:")
    print(f"  rk4 per step           p = {fit_exponent(fit['modes'], fit['rk4_step']):.2f}")
    print(f"  rosenbrock per step    p = {fit_exponent(fit['modes'], fit['ros_step']):.2f}")
    print(f"  rk4 per simulated s    p = {fit_exponent(fit['modes'], fit['rk4_sim']):.2f}"
          "  (stable dt shrinks as 1/omega_max ~ 1/n^2 once omega_max dt > 2.5)")  # fmt: skip
    print("  rosenbrock per sim. s  = per step (dt fixed at 2 ms)")
    print(
        "break-even: rosenbrock at 2 ms beats rk4 once omega_max > 2.5 x (ros/rk4 step cost) /"
        f" 2 ms, i.e. ~{2.5 * np.median(ratios) / DT_CONTROL:.0f} rad/s at the median ratio"
        f" {np.median(ratios):.1f}"
    )


if __name__ == "__main__":
    main()
