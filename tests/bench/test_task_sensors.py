"""Sensor noise in benchmark tasks (issue 15): `flexible_rest_to_rest_noisy` is the exact
task with band-limited measurement noise on the hub angle and rate through the native
`Disturbed` wrapper; the exact task is unchanged, the noise is seeded (bit-identical again and
for any thread count) and reaches the torque as the gains say. The version 2 tasks add
quantized sensors and a one-period input delay (the native `SensorActuator` wrapper) to the
same plants."""

from __future__ import annotations

import numpy as np

from flexarm import bench
from flexarm import controllers as C


def _short(name: str) -> bench.Task:
    return bench.task(name).replace(n_eval=16, steps=300)


def test_noisy_task_is_the_exact_task_with_hub_sensor_noise() -> None:
    exact, noisy = _short("flexible_rest_to_rest"), _short("flexible_rest_to_rest_noisy")
    assert exact.sensor_noise == () and "Sensors: exact state." in exact.doc
    nq = exact.nominal.nq
    assert noisy.sensor_noise == ((0, 1e-3, 300.0), (nq, 2e-2, 300.0))
    assert "noise on the hub angle" in noisy.doc
    # Same plants and starts: only the sensors differ.
    np.testing.assert_array_equal(noisy.plants("eval").x0, exact.plants("eval").x0)
    assert noisy.plants("eval").params.keys() == exact.plants("eval").params.keys()


def test_noise_reaches_the_torque_through_the_gains_and_is_seeded() -> None:
    exact, noisy = _short("flexible_rest_to_rest"), _short("flexible_rest_to_rest_noisy")
    # A pure hub-angle P law (kd = 0): the torque differs from the exact run by -kp n(t),
    # n the angle noise, as long as the states have not drifted apart: at the first control
    # sample they are equal, so u_noisy - u_exact = -kp n(0) exactly there.
    kp = 1.0
    law = C.JointPD(list(exact.x_ref[:1]), [kp], [0.0])
    u_exact = exact.run(law, "eval", threads=1).result.u[:, 0, 0]
    first = noisy.run(law, "eval", threads=1).result
    delta = first.u[:, 0, 0] - u_exact
    assert np.all(delta != 0.0)
    # 16 independent draws of n(0) (the process starts in its stationary distribution):
    # their sample std is the angle noise's 1 mrad within 0.5 .. 1.6 (for 16 Gaussian draws
    # it falls outside with probability < 1e-3; the draws are fixed by the seed, so the test
    # is deterministic).
    assert 0.5e-3 < np.std(delta) / kp < 1.6e-3
    # Seeded: the same run again, with another thread count, is bit-identical.
    again = noisy.run(law, "eval", threads=2).result
    np.testing.assert_array_equal(again.u, first.u)
    np.testing.assert_array_equal(again.x, first.x)


def test_version_2_tasks_quantize_and_delay_on_the_same_plants() -> None:
    step = 2 * np.pi / 4096
    for v1_name, v2_name, joints, law in (
        ("flexible_rest_to_rest_noisy", "flexible_rest_to_rest@v2", 1, "pd"),
        ("acrobot_balance", "acrobot_balance@v2", 2, "lqr"),
    ):
        v1, v2 = _short(v1_name), _short(v2_name)
        assert v2.version == 2 and v2.label == v2_name and "late" in v2.doc
        assert bench.task(v1.label).label == v1.label  # the printed label names version 1
        nq = v2.nominal.nq
        expected = tuple((i, step) for i in range(joints))
        assert v2.quantization == expected + tuple((nq + i, 0.01) for i in range(joints))
        assert v2.input_delay == 1 and v2.sensor_noise == v1.sensor_noise
        np.testing.assert_array_equal(v2.plants("eval").x0, v1.plants("eval").x0)
        family = bench.family(v2, law)
        start = family.build(family.start)
        late, prompt = v2.run(start, "eval", threads=1), v1.run(start, "eval", threads=1)
        assert late.result.ok.all() and np.isfinite(late.cost).all()
        # The first control period (the first record's) passes without input.
        assert np.all(late.result.u[:, 0] == 0.0) and np.all(prompt.result.u[:, 0] != 0.0)
        again = v2.run(start, "eval", threads=2)
        np.testing.assert_array_equal(again.result.x, late.result.x)
