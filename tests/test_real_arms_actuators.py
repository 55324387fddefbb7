"""Real arms (issue 12), the actuators: model-based controllers through gears, rotor inertia
and DC motors (the law's joint torque divided by the input gain), and the engine's input
saturation and pure delay (model parameters `input_min`, `input_max`, `input_delay`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C
from flexarm.errors import ParameterError, ParameterTypeError

GEARED = dict(gear=(3.0, 2.0), rotor_inertia=(0.01, 0.02))
# n K_t / R = 5 * 0.2 / 1 = 1 N m/V (joint 1), 2 * 0.1 / 0.5 = 0.4 N m/V (joint 2); back-EMF
# friction n^2 K_t K_e / R = 1 and 0.16 N m s/rad.
VOLTAGE = dict(input_type="voltage", gear=(5.0, 2.0), torque_constant=(0.2, 0.1),
               back_emf=(0.2, 0.1), resistance=(1.0, 0.5),
               rotor_inertia=(0.001, 0.002))  # fmt: skip


def _arms(actuated: tuple[bool, bool]) -> dict[str, fa.TwoLinkArm]:
    base = dict(b1=0.1, b2=0.1, actuated=actuated)
    return {
        "plain": fa.TwoLinkArm.spong1995(**base),
        "geared": fa.TwoLinkArm.spong1995(**base, **GEARED),
        "voltage": fa.TwoLinkArm.spong1995(**base, **VOLTAGE),
    }


STATES = np.random.default_rng(12).uniform(-1.5, 1.5, (6, 4))


@pytest.mark.parametrize("name", ["plain", "geared", "voltage"])
def test_computed_torque_imposes_the_outer_loop_acceleration(name: str) -> None:
    """Closed form: on a fully actuated rigid arm computed torque makes `qdd = v = qdd_r + Kd
    (qd_r - qd) + Kp (q_r - q)` exactly, through a gear with rotor inertia and through a DC
    motor with voltage input as on direct drive (the model's own forward dynamics, evaluated
    at the commanded input, 1e-11 relative to the accelerations' size)."""
    arm = _arms((True, True))[name]
    qr, kp, kd = np.array([0.4, -0.3]), np.array([16.0, 9.0]), np.array([8.0, 6.0])
    law = C.ComputedTorque(qr, kp, kd).build(arm)
    for x in STATES:
        u = law.control(0.0, x)
        v = kp * (qr - x[:2]) - kd * x[2:]
        qdd = arm.forward_dynamics(x, u)[2:]
        np.testing.assert_allclose(qdd, v, rtol=0, atol=1e-11 * (1 + np.abs(v).max()))


def test_computed_torque_on_geared_and_motor_arms_tracks_the_closed_form() -> None:
    """Critically damped loops (`kp = w^2`, `kd = 2 w`, `w = 4 /s`) from rest: each joint's
    error follows `e(t) = e0 (1 + w t) exp(-w t)` in continuous time. Sampled with a
    zero-order hold the deviation from it is first order in `dt`: it halves (ratio 2 within
    10 %) from `dt = 2 ms` to `1 ms` on the geared and the voltage-driven arm as on the plain
    one, and stays below 1e-3 rad (a wrong gain would leave an error that does not shrink)."""
    w, qr = 4.0, np.array([0.5, -0.4])
    law = C.ComputedTorque(qr, w * w, 2 * w)
    for name, arm in _arms((True, True)).items():
        devs = []
        for dt in (2e-3, 1e-3):
            steps = round(2.0 / dt)
            t = np.arange(steps + 1) * dt
            exact = qr - qr[None, :] * ((1 + w * t) * np.exp(-w * t))[:, None]
            res = fa.rollout(arm, law, np.zeros(4), dt=dt, steps=steps)
            devs.append(np.abs(res.x[0, :, :2] - exact).max())
        print(f"{name}: max |q - q_exact| = {devs[0]:.3e}, {devs[1]:.3e} rad")
        assert devs[1] < 1e-3, name
        assert devs[0] / devs[1] == pytest.approx(2.0, rel=0.1), name


def test_collocated_pfl_and_swing_up_impose_the_elbow_acceleration() -> None:
    """Collocated PFL on an Acrobot makes `qdd_2 = v` exactly (Spong 1994) behind a gear with
    rotor inertia and a voltage-driven motor alike; so does the energy swing-up's inner loop
    while unsaturated (its `v = -k1 q2 - k2 q2' + k3 q1' (E - E_top)`)."""
    for name, arm in _arms((False, True)).items():
        pfl = C.CollocatedPFL([0.3], 25.0, 10.0).build(arm)
        swing = C.EnergySwingUp(u_max=1e6).build(arm)
        e_top = sum(arm.energy([math.pi, 0.0, 0.0, 0.0]))
        for x in STATES:
            v = 25.0 * (0.3 - x[1]) - 10.0 * x[3]
            qdd = arm.forward_dynamics(x, pfl.control(0.0, x))[2:]
            assert qdd[1] == pytest.approx(v, rel=1e-11, abs=1e-11), name
            v = -20.0 * x[1] - 5.0 * x[3] + 10.0 * x[2] * (sum(arm.energy(x)) - e_top)
            qdd = arm.forward_dynamics(x, swing.control(0.0, x))[2:]
            assert qdd[1] == pytest.approx(v, rel=1e-11, abs=1e-11), name


def test_seed_backstepping_on_the_dm_control_acrobot() -> None:
    """The seed's backstepping commands `qdd_2 = -k3 q2' - e3 - k4 e4` (`e3 = q2`,
    `e4 = q2' + k3 e3`): met exactly on dm_control's acrobot (gear 2) as on direct drive."""
    k = (1.0, 1.0, 10.0, 10.0)
    for arm in (fa.Acrobot.dm_control(), fa.Acrobot.dm_control(gear=(1.0, 1.0))):
        law = C.SeedBackstepping(*k).build(arm)
        for x in STATES:
            e3 = (x[1] + math.pi) % (2 * math.pi) - math.pi
            v = -k[2] * x[3] - e3 - k[3] * (x[3] + k[2] * e3)
            qdd = arm.forward_dynamics(x, law.control(0.0, x))[2:]
            assert qdd[1] == pytest.approx(v, rel=1e-11, abs=1e-11)


def test_voltage_linearization_is_the_plain_one_with_motor_gain_and_back_emf() -> None:
    """Closed form: with `tau = g V - c qdot` (`g = n K_t / R`, `c = n^2 K_t K_e / R`) the
    voltage Acrobot's linearization at the upright is the direct-drive arm's with `B` scaled by
    `g` and the elbow friction raised by `c`, the rotor's `n^2 J_m` on `M22`; the LQR designed on
    it balances the motor-driven arm from a perturbed upright (swing_up_and_balance)."""
    motor = dict(input_type="voltage", gear=(1.0, 10.0), torque_constant=(0.1, 0.05),
                 back_emf=(0.1, 0.05), resistance=(1.0, 0.5),
                 rotor_inertia=(0.0, 1e-4))  # fmt: skip
    g, c = 10 * 0.05 / 0.5, 100 * 0.05 * 0.05 / 0.5
    arm = fa.Acrobot.spong1995(**motor)
    top = np.array([math.pi, 0.0, 0.0, 0.0])
    a, b = arm.linearization(top)
    m = arm.mass_matrix(top[:2])
    plain = fa.Acrobot.spong1995(b2=c)
    mp = plain.mass_matrix(top[:2])
    np.testing.assert_allclose(m - mp, [[0.0, 0.0], [0.0, 100 * 1e-4]], atol=1e-15)
    minv = np.linalg.inv(m)
    np.testing.assert_allclose(b[2:, 0], minv @ [0.0, g], rtol=1e-12)
    np.testing.assert_allclose(a[2:, 3], -minv @ [0.0, c], rtol=1e-12)
    ctrl = C.swing_up_and_balance(arm, u_max=1e3, level=1e9, leave_level=None)
    x0 = top + np.array([0.05, -0.05, 0.0, 0.0])
    res = fa.rollout(arm, ctrl, x0, dt=0.002, steps=5000, record_every=100)
    err = res.x[0, -1] - top
    print(f"voltage acrobot balanced: |x - x_top| = {np.abs(err).max():.2e}")
    assert np.abs(err).max() < 1e-4


def test_torque_gain_laws_still_refuse_a_geared_model() -> None:
    """JointPD's gains are joint torques per error: a gear is refused, naming the gain."""
    with pytest.raises(ParameterError, match="gain 2"):
        C.JointPD([0.0], 1.0, 1.0).build(fa.Acrobot.dm_control())


# ---------------------------------------------------------------------------------------------
# Input saturation and delay (flexcore::model::actuation, rollout::actuation).


def _pendubot(**changes: object) -> fa.TwoLinkArm:
    """A horizontal arm driven at the shoulder, with friction at both joints: under a constant
    shoulder torque `tau` it settles to the rigid rotation `qdot = tau / b1`."""
    return fa.TwoLinkArm.spong1995(gravity=(0.0, 0.0), actuated=(True, False), b1=2.0, b2=0.5,
                                   **changes)  # fmt: skip


def test_saturation_clips_and_records_the_applied_input() -> None:
    """A command of 100 N m against `input_max = 10 N m`: every recorded input is 10 exactly,
    and the arm settles at the closed-form speed of the clipped torque, `10 / b1 = 5 rad/s`
    (not `100 / b1`; RK4 at 10 ms over 60 s; the slow time constants, the rigid arm's 4.66
    kg m^2 over `b1` and the elbow's decay in the centrifugal field, are about 2 s, so the
    transient is below 1e-6)."""
    arm = _pendubot(input_min=(-10.0, -7.0), input_max=(10.0, 7.0))
    steps = 6000
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), 100.0)), np.zeros(4), dt=0.01,
                     steps=steps)  # fmt: skip
    assert np.all(res.u == 10.0)
    assert res.x[0, -1, 2] == pytest.approx(10.0 / 2.0, rel=1e-6)
    # The same run commanded 10 N m without limits is the same trajectory, bit for bit.
    free = fa.rollout(_pendubot(), C.OpenLoop(np.full((steps, 1), 10.0)), np.zeros(4),
                      dt=0.01, steps=steps)  # fmt: skip
    np.testing.assert_array_equal(res.x, free.x)


def test_voltage_saturation_gives_the_motor_closed_form() -> None:
    """A DC motor (n = 5, K_t = K_e = 0.2, R = 1) commanded 40 V behind a 15 V limit settles
    at `n K_t V / (R b1 + n^2 K_t K_e) = 15 / 3 = 5 rad/s`, the speed of 15 V."""
    motor = dict(input_type="voltage", gear=(5.0, 1.0), torque_constant=(0.2, 0.1),
                 back_emf=(0.2, 0.1), resistance=(1.0, 1.0))  # fmt: skip
    arm = _pendubot(input_min=(-15.0, 0.0), input_max=(15.0, 0.0), **motor)
    steps = 6000
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), 40.0)), np.zeros(4), dt=0.01,
                     steps=steps)  # fmt: skip
    assert np.all(res.u == 15.0)
    assert res.x[0, -1, 2] == pytest.approx(5.0, rel=1e-6)


@pytest.mark.parametrize("mode", ["native", "callback"])
def test_delay_shifts_the_input_record_by_whole_periods(mode: str) -> None:
    """With `input_delay = d` the input applied in control period `k` is the command of period
    `k - d` (zero before): the records of `u` shift by exactly `d * control_every` samples and,
    starting at rest at the hanging equilibrium (which zero input keeps exactly), so do the
    states, bit for bit; in the batch engine (native law) and in lockstep (Python callback)."""
    d, every, steps = 3, 2, 400
    periods = steps // every
    cmd = 0.8 * np.sin(0.05 * np.arange(periods))[:, None]
    if mode == "native":
        law: object = C.OpenLoop(cmd)
    else:
        law = C.Callback(lambda t, x: cmd[None, min(round(t / (every * 0.01)), periods - 1)])
    x0 = np.zeros(4)
    kw = dict(dt=0.01, steps=steps, control_every=every)
    plain = fa.rollout(_pendubot(), law, x0, **kw)
    late = fa.rollout(_pendubot(input_delay=d), law, x0, **kw)
    shift = d * every
    assert np.all(late.u[0, :shift] == 0.0)
    np.testing.assert_array_equal(late.u[0, shift:-1], plain.u[0, : -shift - 1])
    assert np.all(late.x[0, : shift + 1] == 0.0)
    np.testing.assert_array_equal(late.x[0, shift:], plain.x[0, : steps + 1 - shift])


def test_delay_and_saturation_in_the_simulator_match_the_batch() -> None:
    """The persistent simulator applies the same delay line and limits: stepping it with the
    commands gives the batch rollout's states bit for bit, and a reset empties the line."""
    arm = _pendubot(input_delay=2, input_min=(-0.5, 0.0), input_max=(0.5, 0.0))
    cmd = np.linspace(-1.0, 1.0, 50)[:, None]
    x0 = np.array([0.1, 0.0, 0.0, 0.0])
    res = fa.rollout(arm, C.OpenLoop(cmd), x0, dt=0.01, steps=50)
    sim = fa.Simulator(arm, x0, dt=0.01)
    for run in range(2):
        states = [sim.state[0].copy()]
        for k in range(50):
            states.append(sim.step(cmd[k][None, :])[0].copy())
        np.testing.assert_array_equal(np.array(states), res.x[0], err_msg=f"run {run}")
        sim.reset(x0[None, :])


def test_actuation_parameters_are_checked() -> None:
    with pytest.raises(ParameterError, match=r"input_min\[1\], input_max\[1\]"):
        fa.Acrobot.spong1995(input_min=(0.0, 2.0), input_max=(0.0, 1.0))
    with pytest.raises(ParameterError, match="input_delay"):
        fa.Acrobot.spong1995(input_delay=-1)
    with pytest.raises(ParameterError, match="input_delay"):
        fa.Acrobot.spong1995(input_delay=10**7)
    # A float where an integer is expected is a type error (as `modes=2.5`).
    with pytest.raises(
        ParameterTypeError, match="input_delay must be an integer >= 0, got float 1.5"
    ):
        fa.Acrobot.spong1995(input_delay=1.5)


def test_no_actuation_keeps_the_simd_path_and_a_limit_leaves_it() -> None:
    """Without limits or delay the StateFeedback batch runs in SIMD lanes; a limit nothing
    reaches (1e300) takes the scalar path and agrees to rounding (1e-12)."""
    x0 = np.random.default_rng(5).uniform(-0.5, 0.5, (8, 4))
    ctrl = C.StateFeedback(np.array([[1.0, 2.0, 0.3, 0.4]]))
    a = fa.rollout(fa.Acrobot.spong1995(), ctrl, x0, dt=0.01, steps=200)
    far = fa.Acrobot.spong1995(input_min=(-1e300, -1e300), input_max=(1e300, 1e300))
    b = fa.rollout(far, ctrl, x0, dt=0.01, steps=200)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
