"""What a hub drive costs the single flexible link (not a test: timings are never asserted).

A drive term (`flexcore::model::joint_extras`: gear, rotor inertia, friction, stops, DC motor)
keeps the link's scalar fast path (the modal block solved once; the drive's torques join the
hub torque) but leaves the SIMD lanes, which run the plain hub; the dense path (`M` and `h`
assembled and Cholesky-solved at every evaluation, `FlexibleLink::forward_dynamics_dense`) is
what a driven link cost before the terms were folded into the fast path. Side by side in one
run, interleaved, best of `R`: the classic link (3 modes) plain (lanes), with an input limit
only (scalar fast path, no drive term), with Coulomb friction and with a geared voltage motor
(scalar fast path with the drive); batch N = 256, RK4 at 1 ms for 1 s under the same hub PD
law, final states only, one thread. Prints the wall time of each and its ratio to the
plain link, and the load (`uptime`): the 2 cores are shared, so read the ratios, not the times.

Usage: python benchmarks/drive_dense_path.py [--repeat R] [--batch N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexarm as fa

CASES = {
    "plain (fast path, SIMD lanes)": {},
    "input_max only (scalar fast path)": {"input_max": 1e3},
    "coulomb (scalar fast path + drive)": {"coulomb": 0.05, "friction_smoothing": 0.05},
    "geared voltage motor (fast + drive)": {
        "input_type": "voltage", "gear": 5.0, "torque_constant": 0.2, "back_emf": 0.2,
        "resistance": 1.0, "rotor_inertia": 1e-4,
    },
}  # fmt: skip


def pd(model: fa.Model) -> fa.controllers.StateFeedback:
    """Hub PD towards 0.5 rad: `u = -K (x - x_ref)`."""
    gain = np.zeros((1, model.nx))
    gain[0, 0], gain[0, model.nq] = 2.0, 0.5
    x_ref = np.zeros(model.nx)
    x_ref[0] = 0.5
    return fa.controllers.StateFeedback(gain, x_ref=x_ref)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    args = parser.parse_args()
    models = {name: fa.FlexibleLink.classic(**changes) for name, changes in CASES.items()}
    rng = np.random.default_rng(0)
    x0 = np.zeros((args.batch, models["input_max only (scalar fast path)"].nx))
    x0[:, 0] = rng.uniform(-0.3, 0.3, args.batch)
    best = dict.fromkeys(models, np.inf)
    for _ in range(args.repeat):
        for name, model in models.items():
            start = time.perf_counter()
            fa.rollout(model, pd(model), x0, dt=1e-3, steps=1000, record_every=0, threads=1)
            best[name] = min(best[name], time.perf_counter() - start)
    print(f"load: {os.popen('uptime').read().strip()}")
    base = best["plain (fast path, SIMD lanes)"]
    for name, t in best.items():
        print(f"{name:36s} {t * 1e3:8.1f} ms  {t / base:5.2f}x")


if __name__ == "__main__":
    main()
