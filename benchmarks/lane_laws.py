"""Controllers without a SIMD law on the lane path against the scalar engine, in one run (not a
test: timings are never asserted).

The lanes run such a controller lane by lane through its own scalar instances while the plant
advances `W` rollouts at a time in SIMD lanes (`rollout/lane_instances.rs`); `FLEXARM_LANES=off`
runs the same batch on the scalar engine. Cases, batch N = 256 from random starts, RK4, every
step recorded:

- the Acrobot (Spong 1995) under `swing_up_and_balance`, dt = 5 ms, 5 s;
- the flexible link (3 modes, `benchmarks/rollout_flexible.py`'s) under a hub `JointPD` and
  under the bench's strain PD with encoder and tachometer noise (`Disturbed`), dt = 1 ms, 1 s;
- a rigid two-link planar chain under `ComputedTorque` along a quintic, dt = 1 ms, 1 s;
- the flexible-joint arm of `benchmarks/rollout_chain.py` under a PD on the motor angles
  (state feedback) with quantized encoders (`SensorActuator`), 0.5 ms, 0.5 s;
- one tuning generation of `flexible_rest_to_rest@v2` (64 strain-PD candidates x 32 plants,
  noisy, quantized, delayed sensors: `Task.run`'s batch).

The two engines alternate, best of `--repeat` wall times each, on 1 thread (`--threads`);
the script checks that both give the same bits. The 2 cores are shared: state the load
(printed) with the figures.

Usage: python benchmarks/lane_laws.py [--repeat R] [--batch N] [--threads T]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Callable, Iterator

import numpy as np

import flexarm as fa
from flexarm import bench
from flexarm.controllers import (
    ComputedTorque,
    Disturbed,
    JointPD,
    JointPDStrainFeedback,
    Noise,
    SensorActuator,
    StateFeedback,
    swing_up_and_balance,
)


@contextlib.contextmanager
def engine(name: str) -> Iterator[None]:
    """Runs the block on the lanes (`"lanes"`) or the scalar engine (`"scalar"`)."""
    old = os.environ.get("FLEXARM_LANES")
    os.environ["FLEXARM_LANES"] = "off" if name == "scalar" else "on"
    try:
        yield
    finally:
        if old is None:
            del os.environ["FLEXARM_LANES"]
        else:
            os.environ["FLEXARM_LANES"] = old


def starts(model: fa.Model, n: int, spread: float, seed: int) -> np.ndarray:
    """`(n, nx)` starts: joint angles within `spread` rad of 0, the rest small."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-0.01, 0.01, (n, model.nx))
    x0[:, : model.n_joints] = rng.uniform(-spread, spread, (n, model.n_joints))
    return x0


def motor_pd() -> StateFeedback:
    """A PD on the flexible-joint arm's motor angles towards (0.5, -0.3) rad (x = [links,
    motors, their rates]; JointPD drives joints, which this arm's motors do not)."""
    gain = np.zeros((2, 8))
    gain[[0, 1], [2, 3]], gain[[0, 1], [6, 7]] = 30.0, 3.0
    return StateFeedback(gain, x_ref=[0.5, -0.3, 0.5, -0.3, 0, 0, 0, 0], u_max=20.0)


def cases(n: int) -> list[tuple[str, Callable[[int | None], fa.RolloutResult]]]:
    """(name, run(threads)) of every case."""
    acrobot = fa.Acrobot.spong1995()
    link = fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1, tip_mass=0.1,
        modes=3, damping_ratio=0.01,
    )  # fmt: skip
    chain = fa.PlanarChain(
        [fa.Link.rigid(1.0, 0.8, com=0.4, inertia=0.05),
         fa.Link.rigid(0.6, 0.6, com=0.3, inertia=0.02)],
        gravity=(0.0, -9.81),
    )  # fmt: skip
    arm = fa.FlexibleJointArm(
        [fa.Link.rigid(1.0, 0.8, com=0.4, inertia=0.05),
         fa.Link.rigid(0.6, 0.6, com=0.3, inertia=0.02)],
        [fa.ElasticJoint(0.3, 80.0), fa.ElasticJoint(0.1, 40.0)],
        gravity=(0.0, -9.81),
    )  # fmt: skip
    quintic = fa.references.quintic([0.0, 0.0], [1.0, -0.5], 0.8)
    noise = [Noise(1e-3, 200.0, index=0, channel="measurement"),
             Noise(1e-2, 200.0, index=link.nq, channel="measurement")]  # fmt: skip
    strain = JointPDStrainFeedback(0.5, kp=10.0, kd=2.0, ks=-5.0, ksd=-1.0, u_max=5.0)
    acro_x0 = starts(acrobot, n, 0.05, 1)
    plan = [
        ("Acrobot, swing_up_and_balance", acrobot, swing_up_and_balance(acrobot), acro_x0,
         0.005, 1000),
        ("flexible link, hub JointPD", link, JointPD(0.5, kp=10.0, kd=2.0), starts(link, n, 0.3, 2),
         0.001, 1000),
        ("flexible link, noisy strain PD", link, Disturbed(strain, noise, seed=3),
         starts(link, n, 0.3, 2), 0.001, 1000),
        ("rigid chain, ComputedTorque", chain, ComputedTorque(quintic, 100.0, 20.0),
         starts(chain, n, 0.3, 4), 0.001, 1000),
        ("flexible-joint arm, quantized motor PD", arm,
         SensorActuator(motor_pd(), {0: 1e-3, 1: 1e-3}), starts(arm, n, 0.2, 5), 0.0005, 1000),
    ]  # fmt: skip

    def run_case(model, ctrl, x0, dt, steps):
        return lambda threads: fa.rollout(model, ctrl, x0, dt=dt, steps=steps, threads=threads)

    out = [(name, run_case(*rest)) for name, *rest in plan]
    task = bench.task("flexible_rest_to_rest@v2").replace(n_train=32)
    fam = bench.family(task, "strain_pd")
    rng = np.random.default_rng(1)
    members = [fam.build(fam.from_unit(v)) for v in rng.uniform(0, 1, (64, len(fam.start)))]
    out.append(("generation flexible_rest_to_rest@v2, 64 x 32",
                lambda threads: task.run(members, "train", threads=threads).result))  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    print(f"batch N = {args.batch} (generation: 2048), {args.threads} thread(s), best of "
          f"{args.repeat}, SIMD {fa.build_info()['simd_level']}, load "
          f"{os.getloadavg()[0]:.1f}\n")  # fmt: skip
    print(f"{'case':<46}{'scalar s':>10}{'lanes s':>10}{'lanes/scalar':>14}  same bits")
    for name, run in cases(args.batch):
        best = {"scalar": np.inf, "lanes": np.inf}
        res = {}
        for _ in range(args.repeat):
            for key in best:
                with engine(key):
                    t0 = time.perf_counter()
                    res[key] = run(args.threads)
                    best[key] = min(best[key], time.perf_counter() - t0)
        same = all(
            np.array_equal(getattr(res["lanes"], f).view(np.uint64),
                           getattr(res["scalar"], f).view(np.uint64))
            for f in ("x", "u", "x_final")
        )  # fmt: skip
        same = same and np.array_equal(res["lanes"].status, res["scalar"].status)
        ratio = best["scalar"] / best["lanes"]
        print(f"{name:<46}{best['scalar']:>10.3f}{best['lanes']:>10.3f}{ratio:>13.2f}x  {same}")


if __name__ == "__main__":
    main()
