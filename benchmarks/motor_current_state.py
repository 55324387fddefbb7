"""What the motor current as a state costs, side by side in one run (not a test: timings are
never asserted).

The same voltage-driven Acrobot (Spong 1995, `input_type="voltage"`) with the algebraic
current (`inductance = 0`, `x = [q, qdot]`, `nx = 4`) and with the current a state
(`inductance = 5 mH`, `nx = 5`), under the same LQR balance, N rollouts of `steps` steps at
`dt = 0.1 ms` (which resolves `L / R = 5 ms`), for RK4 and the Rosenbrock method. Neither
takes the SIMD lanes (a motor model leaves them). The ratio column is per rollout-step,
inductive over algebraic; the Rosenbrock ratio includes the change of its Jacobian from the
structured `M^-1 d(B u - h)/dx` (2 nq columns) to dual numbers through the whole state
derivative (nx columns).

Usage: python benchmarks/motor_current_state.py [--n N] [--steps S] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexarm as fa
from flexarm.controllers import StateFeedback


def acrobot(inductance: float) -> fa.Acrobot:
    return fa.Acrobot.spong1995(input_type="voltage", torque_constant=(0.5, 0.5),
                                back_emf=(0.5, 0.5), resistance=(1.0, 1.0),
                                inductance=(0.0, inductance))  # fmt: skip


def seconds_per_step(model: fa.Acrobot, integrator: str, n: int, steps: int, repeat: int) -> float:
    """Best-of-`repeat` seconds per rollout-step of an LQR balance from `n` perturbed starts."""
    x_up = model.upright()
    q = np.diag([10.0, 10.0, 1.0, 1.0] + [0.01] * (model.nx - 4))
    ctrl = StateFeedback.lqr(model, x_up, q, np.array([[0.01]]))
    x0 = np.tile(x_up, (n, 1))
    x0[:, 0] += np.linspace(-0.05, 0.05, n)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=1e-4, steps=steps, integrator=integrator,
                         record_every=steps, threads=1)  # fmt: skip
        best = min(best, (time.perf_counter() - start) / (n * steps))
        assert (res.status == "ok").all()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} (1 min), 1 thread, N = {args.n}, "
          f"{args.steps} steps")  # fmt: skip
    print(f"{'integrator':<12}{'L = 0 (us/step)':>18}{'L = 5 mH (us/step)':>21}{'ratio':>8}")
    for integrator in ("rk4", "rosenbrock"):
        # Interleaved, best of `repeat` each: on a loaded machine the minimum is the least
        # disturbed run of each, taken over the same stretch of time.
        plain = current = float("inf")
        for _ in range(args.repeat):
            plain = min(plain, seconds_per_step(acrobot(0.0), integrator, args.n, args.steps, 1))
            current = min(
                current, seconds_per_step(acrobot(5e-3), integrator, args.n, args.steps, 1)
            )
        print(f"{integrator:<12}{plain * 1e6:>18.3f}{current * 1e6:>21.3f}"
              f"{current / plain:>8.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
