"""The spec kinds of issue 16 (`pid`, `lqi`, `disturbed`, `trajectory_tracking`): the
command's rollout equals the library's controller built from the same numbers, and bad keys
are named."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm._io import load_npz
from flexarm.cli import spec as sp

LINK = """
[model]
preset = "flexible_link.classic"

[reference]
state = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[simulation]
dt = 0.001
duration = 1.0
record_every = 10

[initial]
kind = "list"
states = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
"""


def _error(controller: str) -> str:
    """The `SpecError` of the spec with this `[controller]` (resolved in this process: the
    command prints the same message, see `test_bad_integral_kind_keys_are_named`)."""
    doc = sp.tomllib.loads(LINK + "\n[controller]\n" + controller)
    with pytest.raises(sp.SpecError) as info:
        sp.resolve(sp.validate(doc))
    return str(info.value)


def _run(cli, tmp_path, controller: str):
    spec = tmp_path / "s.toml"
    spec.write_text(LINK + "\n[controller]\n" + controller)
    out = tmp_path / "s.npz"
    return cli("rollout", spec, "-o", out, "--quiet"), out


def test_pid_and_lqi_specs_equal_the_library(cli, tmp_path):
    model = fa.FlexibleLink.classic()
    proc, out = _run(cli, tmp_path, 'kind = "pid"\nkp = 4.0\nki = 1.0\nkd = 1.2\nu_max = 5.0\n')
    assert proc.returncode == 0, proc.stderr
    arrays, meta = load_npz(out)
    c = meta["controller"]
    assert c["kind"] == "pid" and c["joints"] == [0] and c["reference"] == [0.5]
    lib = fa.controllers.PID.on_joints(model, 0.5, kp=4.0, ki=1.0, kd=1.2, u_max=5.0)
    res = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert arrays["x"].tobytes() == res.x.tobytes()

    proc, out = _run(cli, tmp_path, 'kind = "lqi"\nlqr = { Q = [100.0, 1.0, 1.0, 1.0, 1.0, '
                     '1.0, 1.0, 1.0], R = [1.0] }\nQi = [10.0]\nu_max = 5.0\n')  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    arrays, meta = load_npz(out)
    c = meta["controller"]
    x_ref = np.array([0.5, 0, 0, 0, 0, 0, 0, 0], dtype=float)
    lib = fa.controllers.LQI.design(model, np.eye(1, 8), [0.5], x_eq=x_ref, R=[1.0],
                                    Q=[100.0] + [1.0] * 7, Qi=[10.0], u_max=[5.0])  # fmt: skip
    assert np.array_equal(np.array(c["K"]), lib.K) and np.array_equal(np.array(c["Ki"]), lib.Ki)
    res = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert arrays["x"].tobytes() == res.x.tobytes()


def test_bad_integral_kind_keys_are_named(cli, tmp_path):
    proc, _ = _run(cli, tmp_path, 'kind = "pid"\nkp = -1.0\n')
    assert proc.returncode == 2 and "controller.kp" in proc.stderr
    assert _error('kind = "pid"\nkp = -1.0\n') in proc.stderr
    message = _error('kind = "pid"\nkp = 1.0\nanti_windup = "soft"\n')
    assert "controller.anti_windup" in message, message
    message = _error('kind = "lqi"\nQi = [1.0]\n')
    assert "controller.lqr" in message, message
    message = _error('kind = "lqi"\nlqr = { Q = [1.0, 1.0], R = [1.0] }\n')
    assert "controller.lqr.Q" in message, message


def test_a_disturbed_spec_equals_the_library(cli, tmp_path):
    """`kind = "disturbed"` around a `pid` inner table, a torque step and measurement noise:
    the same arrays as `Disturbed(PID.on_joints(...), [Step, Noise], seed)`."""
    proc, out = _run(cli, tmp_path, 'kind = "disturbed"\ninner = { kind = "pid", kp = 4.0, '
                     'ki = 1.0, kd = 1.2 }\nsteps = [[0, 0, 0.5, 0.2]]\n'
                     'noise = [[1, 0, 0.001, 100.0]]\nseed = 3\n')  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    arrays, meta = load_npz(out)
    assert meta["controller"]["inner"]["kind"] == "pid"
    C = fa.controllers
    model = fa.FlexibleLink.classic()
    items = [C.Step(0.5, 0.2), C.Noise(0.001, 100.0, 0, "measurement")]
    lib = C.Disturbed(C.PID.on_joints(model, 0.5, kp=4.0, ki=1.0, kd=1.2), items, seed=3)
    res = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert arrays["x"].tobytes() == res.x.tobytes() and arrays["u"].tobytes() == res.u.tobytes()

    message = _error('kind = "disturbed"\ninner = { kind = "pidd" }\n')
    assert "controller.inner.kind" in message, message
    # Channel 2 is the generalized force (test_disturb_coordinates.py); 3 is none.
    message = _error('kind = "disturbed"\ninner = { kind = "zero" }\nsteps = [[3, 0, 0.5, 0.2]]\n')
    assert "controller.steps[0]" in message, message
    message = _error('kind = "disturbed"\ninner = { kind = "zero" }\nsteps = [[0, 3, 0.5, 0.2]]\n')
    assert "disturbance 0 index = 3 is invalid" in message, message
    # The classic link has nq = 4 coordinates: coordinate 4 is out of range.
    message = _error('kind = "disturbed"\ninner = { kind = "zero" }\nsteps = [[2, 4, 0.5, 0.2]]\n')
    assert "disturbance 0 index = 4 is invalid" in message, message


def test_a_generalized_force_spec_equals_the_library(cli, tmp_path):
    """Channel 2 in the spec: a modal-force pulse and modal noise on the classic link under a
    PID hub law, the same arrays as the library's `Disturbed` with channel "coordinate"."""
    proc, out = _run(cli, tmp_path, 'kind = "disturbed"\ninner = { kind = "pid", kp = 4.0, '
                     'ki = 1.0, kd = 1.2 }\npulses = [[2, 1, 0.2, 0.1, 0.5]]\n'
                     'noise = [[2, 2, 0.05, 50.0]]\nseed = 5\n')  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    arrays, _ = load_npz(out)
    C = fa.controllers
    model = fa.FlexibleLink.classic()
    items = [C.Pulse(0.2, 0.1, 0.5, 1, "coordinate"), C.Noise(0.05, 50.0, 2, "coordinate")]
    lib = C.Disturbed(C.PID.on_joints(model, 0.5, kp=4.0, ki=1.0, kd=1.2), items, seed=5)
    res = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert arrays["x"].tobytes() == res.x.tobytes() and arrays["u"].tobytes() == res.u.tobytes()
    # The force moved the modes (not a silently dropped disturbance).
    calm = fa.rollout(model, C.PID.on_joints(model, 0.5, kp=4.0, ki=1.0, kd=1.2), np.zeros(8),
                      dt=0.001, steps=1000, record_every=10)  # fmt: skip
    assert np.max(np.abs(res.x[0, :, 1] - calm.x[0, :, 1])) > 1e-4


TRACK = """kind = "trajectory_tracking"
trajectory = { output = "tip_angle", y1 = 0.5, duration = 1.0 }
lqr = { Q = [10000.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], R = [1.0] }
u_max = 3.0
"""


def test_a_trajectory_tracking_spec_equals_the_library(cli, tmp_path):
    """The stable inverse of a 0.5 rad tip move plus LQR: the same arrays as
    `TrajectoryTracking.from_inversion(stable_inversion(...), lqr(...))`; with
    `time_varying = true` the gains along the trajectory."""
    from flexarm import inversion as inv

    proc, out = _run(cli, tmp_path, TRACK)
    assert proc.returncode == 0, proc.stderr
    arrays, meta = load_npz(out)
    model = fa.FlexibleLink.classic()
    A, B, Cm = inv.linear_system(model, "tip_angle")
    res = inv.stable_inversion(A, B, Cm, inv.RestToRest(0.0, 0.5, 1.0, smoothness=3),
                               dt=1e-3, accuracy=1e-6)  # fmt: skip
    assert meta["controller"]["t_pre"] == res.t_pre
    q = np.diag([10000.0] + [1.0] * 7)
    lib = fa.controllers.TrajectoryTracking.from_inversion(res, fa.lqr(model, np.zeros(8), q,
                                                           np.eye(1)), u_max=[3.0])  # fmt: skip
    ref = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert arrays["x"].tobytes() == ref.x.tobytes()

    proc, out = _run(cli, tmp_path, TRACK + "time_varying = true\n")
    assert proc.returncode == 0, proc.stderr
    K = inv.time_varying_lqr(model, res.x, res.u, 1e-3, q, np.eye(1))
    lib = fa.controllers.TrajectoryTracking.from_inversion(res, K, u_max=[3.0])
    ref = fa.rollout(model, lib, np.zeros(8), dt=0.001, steps=1000, record_every=10)
    assert load_npz(out)[0]["x"].tobytes() == ref.x.tobytes()


def test_bad_trajectory_tracking_specs_are_named():
    message = _error(TRACK.replace("y1 = 0.5", "y1 = 0.4"))
    assert "reference.state" in message, message
    assert "final rest state" in message, message
    message = _error(TRACK.replace("duration = 1.0", "duration = 1.0, smoothness = 1"))
    assert "controller.trajectory" in message, message
    message = _error(TRACK.replace("{ output", "{ outputs"))
    assert "controller.trajectory" in message, message


def test_an_output_linearization_spec_equals_the_library(cli, tmp_path):
    """`y'' = v` on the reflected tip to its value at the set point (0.5 rad at rest)."""
    spec = 'kind = "output_linearization"\nnatural_frequency = 10.0\nu_max = 5.0\n'
    proc, out = _run(cli, tmp_path, spec)
    assert proc.returncode == 0, proc.stderr
    arrays, meta = load_npz(out)
    assert meta["controller"]["setpoint"] == [0.5]
    C = fa.controllers
    model = fa.FlexibleLink.classic()
    law = C.OutputLinearization.from_natural_frequency(
        "reflected_tip", fa.references.setpoint([0.5]), 10.0, 1.0
    )
    ref = fa.rollout(model, C.Saturated(law, [5.0]), np.zeros(8), dt=0.001, steps=1000,
                     record_every=10)  # fmt: skip
    assert arrays["x"].tobytes() == ref.x.tobytes()
    message = _error(spec + 'output = "tip_speed"\n')
    assert "controller.output" in message, message
