"""Controllers without a SIMD law run in the SIMD lanes through their own scalar instances
(`rollout/lane_instances.rs`): `fa.rollout` gives the same bits with the lanes on and with
`FLEXARM_LANES=off` (the scalar engine), on every model with a lane kernel, for the library's
model-based laws, the switching swing-up, seeded noise, quantization and delay, and a
population of such members. The Rust tests (`crates/flexcore/tests/flexcore/lanes_laws.rs`)
cover every SIMD level, batch sizes 1-9, thread counts and failures."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm.controllers import (
    ComputedTorque,
    Disturbed,
    JointPD,
    JointPDStrainFeedback,
    Noise,
    Population,
    SensorActuator,
    StateFeedback,
    swing_up_and_balance,
)

N = 9  # two lane groups of 4 plus padding, or one of 8 plus one


def starts(model: fa.Model, spread: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-0.02, 0.02, (N, model.nx))
    x0[:, : model.n_joints] = rng.uniform(-spread, spread, (N, model.n_joints))
    return x0


def link() -> fa.FlexibleLink:
    return fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1, tip_mass=0.1,
        modes=2, damping_ratio=0.01,
    )  # fmt: skip


def rigid_links() -> list[fa.Link]:
    return [fa.Link.rigid(1.0, 0.8, com=0.4, inertia=0.05),
            fa.Link.rigid(0.6, 0.6, com=0.3, inertia=0.02)]  # fmt: skip


def noise(model: fa.Model) -> list[Noise]:
    return [Noise(1e-3, 200.0, index=0, channel="measurement"),
            Noise(1e-2, 100.0, index=model.nq, channel="measurement")]  # fmt: skip


def strain_pd(kp: float) -> JointPDStrainFeedback:
    return JointPDStrainFeedback(0.5, kp=kp, kd=2.0, ks=-5.0, ksd=-1.0, u_max=5.0)


def motor_pd() -> StateFeedback:
    """A PD on the flexible-joint arm's motor angles towards (0.5, -0.3) rad (JointPD drives
    the joints, which the motors of this arm do not: x = [links, motors, their rates])."""
    gain = np.zeros((2, 8))
    gain[[0, 1], [2, 3]], gain[[0, 1], [6, 7]] = 30.0, 3.0
    return StateFeedback(gain, x_ref=[0.5, -0.3, 0.5, -0.3, 0, 0, 0, 0], u_max=20.0)


def cases() -> list[tuple[str, fa.Model, fa.controllers.Controller, np.ndarray, float]]:
    acrobot = fa.Acrobot.spong1995()
    flexible = link()
    chain = fa.PlanarChain(rigid_links(), gravity=(0.0, -9.81))
    arm = fa.FlexibleJointArm(
        rigid_links(), [fa.ElasticJoint(0.3, 80.0), fa.ElasticJoint(0.1, 40.0)],
        gravity=(0.0, -9.81),
    )  # fmt: skip
    quintic = fa.references.quintic([0.0, 0.0], [1.0, -0.5], 0.3)
    members = [JointPD(0.5, kp=5.0, kd=1.0), Disturbed(strain_pd(8.0), noise(flexible), seed=2),
               SensorActuator(strain_pd(12.0), {0: 1e-3}, input_delay=1)]  # fmt: skip
    return [
        ("acrobot swing_up_and_balance", acrobot, swing_up_and_balance(acrobot),
         starts(acrobot, 0.3, 1), 0.005),
        ("link noisy strain PD", flexible, Disturbed(strain_pd(10.0), noise(flexible), seed=3),
         starts(flexible, 0.3, 2), 0.001),
        ("chain computed torque", chain, ComputedTorque(quintic, 100.0, 20.0),
         starts(chain, 0.3, 3), 0.001),
        ("joint arm quantized, delayed motor PD", arm,
         SensorActuator(motor_pd(), {0: 1e-3, 1: 1e-3}, input_delay=2),
         starts(arm, 0.2, 4), 0.0005),
        ("link population", flexible, Population(members, 3), starts(flexible, 0.3, 5), 0.001),
    ]  # fmt: skip


@pytest.mark.parametrize("case", range(len(cases())))
def test_lanes_on_and_off_give_the_same_bits(case: int, monkeypatch: pytest.MonkeyPatch) -> None:
    name, model, ctrl, x0, dt = cases()[case]
    runs = {}
    for lanes in ["on", "off"]:
        monkeypatch.setenv("FLEXARM_LANES", lanes)
        runs[lanes] = fa.rollout(model, ctrl, x0, dt=dt, steps=300, threads=2)
    on, off = runs["on"], runs["off"]
    assert on.ok.all(), f"{name}: {on.summary()}"
    for field in ("x", "u", "x_final"):
        a, b = getattr(on, field), getattr(off, field)
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), f"{name}: {field}"
    assert np.array_equal(on.status, off.status), name
    # The law acted: the inputs vary over the rollouts.
    assert np.ptp(on.u[:, -1]) > 0, name
