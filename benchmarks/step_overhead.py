"""Per-step cost of stepping from Python, side by side in one run (not a test: timings are
never asserted).

The same work per step everywhere: gymnasium's Acrobot-v1 physics (unit links, RK4 over one
0.2 s step), except MuJoCo (its own two-link pendulum of the same masses and lengths, RK4 at
0.2 s). Rows:

- `sim.step` of `flexarm.Simulator` at N = 1, 64, 1024 (per call and per environment-step);
- one call of `forward_dynamics`, `mass_matrix`, `bias`, `output`, `linearization` from
  Python (the model class, and the native method alone);
- gymnasium's `Acrobot-v1`: one `env.step` (as `gym.make` wraps it, and unwrapped) and its
  `SyncVectorEnv` of N;
- flexarm's environments: `flexarm/Acrobot-v1` (the bit-for-bit parity vector environment)
  and `flexarm/AcrobotSwingUp-v0` (on the simulator) as vector environments of N;
- `mujoco.mj_step` on the comparable model, if `mujoco` is installed.

Targets on the 2-core machine (issue 14): `sim.step` at N = 1 at most 3 us per call (>= 50x
gymnasium's `step`); at N = 1024 at most 0.1 us per environment-step (>= 1000x gymnasium's
`SyncVectorEnv`); `forward_dynamics` from Python at most 3 us.

Usage: python benchmarks/step_overhead.py [--quick] [--repeat R]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

import flexarm as fa

MJCF = """
<mujoco>
  <option timestep="0.2" integrator="RK4" gravity="0 0 -9.8"/>
  <worldbody>
    <body name="link1">
      <joint name="shoulder" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 -0.5" mass="1" diaginertia="1 1 1"/>
      <body name="link2" pos="0 0 -1">
        <joint name="elbow" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.5" mass="1" diaginertia="1 1 1"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="elbow" gear="1"/></actuator>
</mujoco>
"""


def per_call(fn: Callable[[], object], calls: int, repeat: int) -> float:
    """Best-of-`repeat` seconds per call of `fn` over `calls` calls."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes (checks the script runs)")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    sizes = (1, 4) if args.quick else (1, 64, 1024)
    calls = 20 if args.quick else 2000
    repeat = 1 if args.quick else args.repeat
    rows: list[tuple[str, int, float]] = []

    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(0)
    for n in sizes:
        sim = fa.Simulator(model, rng.uniform(-0.1, 0.1, (n, 4)), dt=0.2, integrator="rk4")
        u = np.zeros((n, 1))
        step = sim.step
        rows.append(
            ("flexarm Simulator.step", n, per_call(lambda s=step, u=u: s(u), calls, repeat))
        )

    x, u1 = np.array([0.1, 0.2, 0.3, 0.4]), np.array([0.5])
    q, qd = x[:2].copy(), x[2:].copy()
    native = model.native
    queries: list[tuple[str, Callable[[], object]]] = [
        ("Model.forward_dynamics", lambda: model.forward_dynamics(x, u1)),
        ("native forward_dynamics", lambda: native.forward_dynamics(x, u1)),
        ("Model.mass_matrix", lambda: model.mass_matrix(q)),
        ("Model.bias", lambda: model.bias(q, qd)),
        ("Model.output tip_position", lambda: model.output(x, "tip_position")),
        ("Model.linearization", lambda: model.linearization(x, u1)),
    ]
    for name, fn in queries:
        rows.append((name, 1, per_call(fn, calls, repeat)))

    try:
        import gymnasium as gym

        import flexarm.envs  # noqa: F401  (registers the ids)
    except ImportError:
        gym = None
    if gym is not None:
        env = gym.make("Acrobot-v1")
        env.reset(seed=0)

        def gym_step() -> None:
            if env.step(1)[3]:
                env.reset()

        rows.append(("gymnasium Acrobot-v1 step (gym.make)", 1, per_call(gym_step, calls, repeat)))
        raw = env.unwrapped
        rows.append(("gymnasium Acrobot-v1 step (unwrapped)", 1,
                     per_call(lambda: raw.step(1), calls, repeat)))  # fmt: skip
        for n in sizes:
            vec_calls = max(5, calls // max(1, n // 8))
            for label, env_id, mode in (
                ("gymnasium SyncVectorEnv Acrobot-v1", "Acrobot-v1", "sync"),
                ("flexarm/Acrobot-v1 vector (parity)", "flexarm/Acrobot-v1", "vector_entry_point"),
                ("flexarm/AcrobotSwingUp-v0 vector", "flexarm/AcrobotSwingUp-v0",
                 "vector_entry_point"),
            ):  # fmt: skip
                venv = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
                venv.reset(seed=0)
                actions = venv.action_space.sample()
                rows.append(
                    (label, n, per_call(lambda v=venv, a=actions: v.step(a), vec_calls, repeat))
                )

    try:
        import mujoco
    except ImportError:
        mujoco = None
    if mujoco is not None:
        mj_model = mujoco.MjModel.from_xml_string(MJCF)
        data = mujoco.MjData(mj_model)
        rows.append(("mujoco mj_step (RK4)", 1,
                     per_call(lambda: mujoco.mj_step(mj_model, data), calls, repeat)))  # fmt: skip

    import os

    info = fa.build_info()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"load average {load:.2f}; flexarm SIMD level {info['simd_level']} "
        f"({info['simd_lanes']} lanes; the simulator steps two-link arms under RK4 in them)"
    )
    print(f"{'what':42s} {'N':>5s} {'us/call':>10s} {'us/env-step':>12s}")
    for name, n, seconds in rows:
        print(f"{name:42s} {n:5d} {seconds * 1e6:10.2f} {seconds * 1e6 / n:12.4f}")


if __name__ == "__main__":
    main()
