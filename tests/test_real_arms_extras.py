"""Real arms (issue 12), the per-joint drive layer (`flexcore::model::joint_extras`) on the
single flexible link's hub, the planar chain's joints and the flexible-joint arm's motors:
reflected rotor inertia, Coulomb and Stribeck friction, stops, DC motors with voltage input,
input limits. Each test checks a closed form or a conservation law."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C
from flexarm.errors import ParameterError

# A horizontal lab bench: the classic link with more modal damping, so that the modes settle
# within seconds (lowest clamped-mass mode about 2 Hz).
BENCH = dict(gravity=(0.0, 0.0), damping_ratio=0.2)
FRICTION = dict(coulomb=0.5, stribeck=0.3, stribeck_velocity=0.1)
MOTOR = dict(input_type="voltage", gear=5.0, torque_constant=0.2, back_emf=0.2, resistance=1.0)


def _fja(**link: object) -> fa.FlexibleJointArm:
    """One horizontal rigid link (1 kg, 0.5 m) behind a spring of 50 N m/rad."""
    joint = fa.ElasticJoint(motor_inertia=0.02, stiffness=50.0, damping=0.5, motor_friction=0.01)
    drive = {k: link.pop(k) for k in ("friction_smoothing", "input_type") if k in link}
    return fa.FlexibleJointArm(
        [fa.Link.rigid(1.0, 0.5, joint_friction=0.05, **link)], [joint], (0.0, 0.0), **drive
    )


def _chain(**link: object) -> fa.PlanarChain:
    """A rigid shoulder and a flexible forearm; joint 1 carries the drive."""
    drive = {k: link.pop(k) for k in ("friction_smoothing", "input_type") if k in link}
    return fa.PlanarChain(
        [fa.Link.rigid(1.0, 0.5, joint_friction=0.05, **link),
         fa.Link.flexible(0.6, 0.5, 2.0, modes=2, joint_friction=0.02)],
        gravity=(0.0, -9.81), **drive,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Gear and rotor inertia: M_mm += n^2 J_m, B = n.


def test_reflected_inertia_and_gear_on_every_model() -> None:
    """Closed form: the motor coordinate's diagonal of `M` grows by `n^2 J_m` and nothing else
    changes (to 1 ulp of the entry); `B` is `n` on the driven coordinate; the kinetic energy
    includes `1/2 n^2 J_m qdot_m^2`."""
    n, jm = 3.0, 0.01
    cases = [
        (fa.FlexibleLink.classic(), fa.FlexibleLink.classic(gear=n, rotor_inertia=jm), 0, 0),
        (_chain(), _chain(gear=n, rotor_inertia=jm), 0, 0),
        (_fja(), _fja(gear=n, rotor_inertia=jm), 1, 0),  # the motor angle q2 = q[1]
    ]
    rng = np.random.default_rng(12)
    for plain, geared, m, k in cases:
        q = rng.uniform(-0.5, 0.5, plain.nq)
        qd = rng.uniform(-1.0, 1.0, plain.nq)
        added = geared.mass_matrix(q) - plain.mass_matrix(q)
        expected = np.zeros_like(added)
        expected[m, m] = n * n * jm
        np.testing.assert_allclose(added, expected, rtol=0, atol=1e-15)
        b = plain.input_matrix(q)
        b[m, k] = n
        np.testing.assert_array_equal(geared.input_matrix(q), b)
        x = np.concatenate([q, qd])
        kinetic = geared.energy(x)[0] - plain.energy(x)[0]
        assert kinetic == pytest.approx(0.5 * n * n * jm * qd[m] ** 2, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------------------------------------
# DC motor: steady speed n K_t V / (R b + n^2 K_t K_e) at constant voltage.


@pytest.mark.parametrize("model", ["flexible_link", "flexible_joint_arm"])
def test_dc_motor_steady_speed_and_current(model: str) -> None:
    """The lab bench (DC motor on the hub, n = 5, K_t = K_e = 0.2, R = 1 ohm) at 6 V settles to
    the rigid rotation at `qdot = n K_t V / (R b + n^2 K_t K_e)` with current
    `i = (V - K_e n qdot) / R`, whose torque `n K_t i` carries the viscous friction `b qdot`
    (`b` the hub's, or for the flexible-joint arm the link's and the motor's together: the
    spring turns with both, stretched by the link's friction). RK4 at 1 ms for 20 s (slowest
    time constant about 0.5 s; the modes, damped at 20 %, decay by e^-50)."""
    volts = 6.0
    if model == "flexible_link":
        arm = fa.FlexibleLink.classic(hub_friction=0.05, **BENCH, **MOTOR)
        b = 0.05
    else:
        arm = _fja(**MOTOR)
        b = 0.05 + 0.01
    g = 5 * 0.2 / 1.0
    assert arm.input_matrix(np.zeros(arm.nq))[arm.nq // 2 if model != "flexible_link" else 0,
                                              0] == g  # fmt: skip
    steps = 20000
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), volts)), np.zeros(arm.nx),
                     dt=1e-3, steps=steps)  # fmt: skip
    x = res.x[0, -1]
    w = x[arm.nq]  # the hub's (or the link's) speed
    w_exact = g * volts / (1.0 * b + 25 * 0.2 * 0.2)
    current = (volts - 0.2 * 5 * x[arm.nq + (1 if model != "flexible_link" else 0)]) / 1.0
    print(f"{model}: {w:.9f} rad/s (closed form {w_exact:.9f}), {current:.9f} A")
    assert w == pytest.approx(w_exact, rel=1e-6)
    assert 5 * 0.2 * current == pytest.approx(b * w, rel=1e-5)
    if model == "flexible_link":  # no modal motion left
        assert np.abs(x[arm.nq + 1 :]).max() < 1e-6 * w
    else:  # the motor turns with the link (the spring's rate is zero)
        assert x[arm.nq + 1] == pytest.approx(w, rel=1e-6)


# ---------------------------------------------------------------------------------------------
# Power balance with friction, stops and a motor: dE/dt = qdot' B u - P_d.


def _all_terms(model: str) -> fa.Model:
    terms = dict(FRICTION, rotor_inertia=0.01, limit_upper=0.3, limit_stiffness=1e3,
                 limit_damping=2.0, **MOTOR)  # fmt: skip
    if model == "flexible_link":
        return fa.FlexibleLink.classic(gravity=(0.0, -9.81), **terms)
    if model == "planar_chain":
        return _chain(**terms)
    return _fja(**terms)


@pytest.mark.parametrize("model", ["flexible_link", "planar_chain", "flexible_joint_arm"])
def test_power_balance_with_friction_stops_and_motor(model: str) -> None:
    """Central difference of `E = T + V` along the flow against `qdot' B u - P_d`, with the
    Coulomb/Stribeck friction, a damped stop (penetrated: joint at 0.35 rad, stop at 0.3) and
    a voltage-driven geared motor with rotor inertia all on; in the friction's smoothing layer
    (joint speed 4e-4 rad/s) and outside it (1e-6 relative or 1e-8 W: step 1e-6 s, so the
    truncation O(h^2), large in the smoothing layer where the speed moves by h qdd ~ eps, and
    the rounding eps |E| / h ~ 1e-10 W both stay below that). The dissipated power is
    positive (the stop is compressed and damped)."""
    arm = _all_terms(model)
    rng = np.random.default_rng(3)
    h = 1e-6
    for speed in (4e-4, 1.3):
        q = rng.uniform(-0.2, 0.2, arm.nq)
        qd = rng.uniform(-0.5, 0.5, arm.nq)
        q[0], qd[0] = 0.35, speed
        x = np.concatenate([q, qd])
        u = np.array(rng.uniform(-3, 3, arm.nu))
        xdot = arm.forward_dynamics(x, u)
        de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
        expected = qd @ arm.input_matrix(q) @ u - arm.dissipated_power(x)
        assert arm.dissipated_power(x) > 0
        assert de == pytest.approx(expected, rel=1e-6, abs=1e-8), (model, speed)


# ---------------------------------------------------------------------------------------------
# Stops: penetration below sqrt(2 T_0 / k).


def test_hub_stop_penetration_is_bounded_by_the_impact_energy() -> None:
    """The horizontal bench's hub, unpowered, reaches its stop at 0.5 rad turning at 2 rad/s
    (beam straight and at rest: `T_0 = J_T qdot^2 / 2 = 1.07 J`). Energy conservation bounds
    the penetration, with the beam's elastic energy `>= 0`, by `sqrt(2 T_0 / k) = 0.0146 rad`
    for `k = 1e4 N m/rad`; the hub bounces back. RK4 at 0.1 ms (contact about
    `pi sqrt(J_T / k) = 23 ms`)."""
    arm = fa.FlexibleLink.classic(gravity=(0.0, 0.0), limit_upper=0.5, limit_stiffness=1e4)
    x0 = np.zeros(arm.nx)
    x0[0], x0[arm.nq] = 0.45, 2.0
    res = fa.rollout(arm, C.ZeroInput(), x0, dt=1e-4, steps=3000)
    x = res.x[0]
    e0 = sum(arm.energy(x0))
    assert e0 == pytest.approx(0.5 * arm.mass_matrix(x0[: arm.nq])[0, 0] * 4.0, rel=1e-12)
    depth = x[:, 0].max() - 0.5
    bound = np.sqrt(2 * e0 / 1e4)
    print(f"hub stop: penetration {depth:.4g} rad, bound {bound:.4g} rad")
    assert 0 < depth <= bound
    assert x[-1, 0] < 0.5 and x[-1, arm.nq] < 0  # left the stop, moving away


# ---------------------------------------------------------------------------------------------
# Friction: a hub at rest under a torque below breakaway creeps at the regularisation's speed.


def test_hub_holds_below_breakaway_and_slips_above() -> None:
    """The horizontal bench's hub with Coulomb 0.5 and Stribeck 0.3 N m (breakaway 0.8 N m,
    `eps = 1e-3 rad/s`) under a constant 0.2 N m: it creeps at the closed-form
    `v = eps atanh(tau / (F_c + F_s exp(-(v/v_s)^2)))` (2.6e-4 rad/s): moved less than
    `v T` over `T = 4 s`, final speed within 1 % of `v`. At 1.2 times breakaway it slides
    (> 0.05 rad). Rosenbrock at 1 ms (the friction's slope at rest makes the system stiff)."""
    arm = fa.FlexibleLink.classic(**BENCH, **FRICTION)
    steps, dt, hold = 4000, 1e-3, 0.2
    v = 1e-3 * np.arctanh(hold / 0.8)
    for _ in range(50):  # fixed point with the Stribeck term (v << v_s: converges at once)
        v = 1e-3 * np.arctanh(hold / (0.5 + 0.3 * np.exp(-((v / 0.1) ** 2))))
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), hold)), np.zeros(arm.nx), dt=dt,
                     steps=steps, integrator="rosenbrock")  # fmt: skip
    x = res.x[0]
    print(f"hub creep: theta(4 s) = {x[-1, 0]:.3e} rad, v = {x[-1, arm.nq]:.4e} ({v:.4e})")
    assert 0 < x[-1, 0] <= v * dt * steps
    assert x[-1, arm.nq] == pytest.approx(v, rel=0.01)
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), 1.2 * 0.8)), np.zeros(arm.nx),
                     dt=dt, steps=steps, integrator="rosenbrock")  # fmt: skip
    assert res.x[0, -1, 0] > 0.05


# ---------------------------------------------------------------------------------------------
# Model-based control through the gains; engine-side input limits.


def test_computed_torque_on_a_geared_voltage_chain() -> None:
    """Closed form: computed torque makes `qdd = v` exactly on a fully actuated rigid chain
    whose joints are a geared motor with rotor inertia and a voltage-driven DC motor (the law
    divides its joint torque by the input gain; the back-EMF is part of the model's `h`);
    1e-11 relative to the accelerations' size."""
    links = [fa.Link.rigid(1.0, 0.6, gear=4.0, rotor_inertia=0.002, coulomb=0.1),
             fa.Link.rigid(0.8, 0.5, gear=2.0, rotor_inertia=0.001, torque_constant=0.3,
                           back_emf=0.3, resistance=2.0, limit_upper=1.0)]  # fmt: skip
    for input_type in ("torque", "voltage"):
        arm = fa.PlanarChain(links, input_type=input_type)
        qr, kp, kd = np.array([0.4, -0.3]), np.array([16.0, 9.0]), np.array([8.0, 6.0])
        law = C.ComputedTorque(qr, kp, kd).build(arm)
        for x in np.random.default_rng(5).uniform(-1.5, 1.5, (6, 4)):
            u = law.control(0.0, x)
            v = kp * (qr - x[:2]) - kd * x[2:]
            qdd = arm.forward_dynamics(x, u)[2:]
            np.testing.assert_allclose(qdd, v, rtol=0, atol=1e-11 * (1 + np.abs(v).max()))


def test_input_limit_on_the_hub_records_the_applied_input() -> None:
    """A 1 N m command behind `input_max = 0.25` is recorded and applied as 0.25 exactly: the
    trajectory equals the unlimited link's under 0.25 N m bit for bit."""
    limited = fa.FlexibleLink.classic(input_max=0.25)
    plain = fa.FlexibleLink.classic()
    steps = 200
    a = fa.rollout(limited, C.OpenLoop(np.full((steps, 1), 1.0)), np.zeros(8), dt=1e-3,
                   steps=steps)  # fmt: skip
    b = fa.rollout(plain, C.OpenLoop(np.full((steps, 1), 0.25)), np.zeros(8), dt=1e-3,
                   steps=steps)  # fmt: skip
    assert np.all(a.u == 0.25)
    np.testing.assert_array_equal(a.x, b.x)


def test_drive_parameters_are_checked_by_name() -> None:
    with pytest.raises(ParameterError, match=r"links\[1\]\.gear = 0 is invalid"):
        fa.PlanarChain([fa.Link.rigid(1.0, 1.0), fa.Link.rigid(1.0, 1.0, gear=0.0)])
    with pytest.raises(ParameterError, match=r"coulomb = -1 is invalid"):
        fa.FlexibleLink.classic(coulomb=-1.0)
    with pytest.raises(ParameterError, match=r"links\[0\]\.limit_lower, links\[0\]\.limit_upper"):
        _fja(limit_lower=1.0, limit_upper=0.5)
    with pytest.raises(ParameterError, match=r'input_type = "amps" is invalid'):
        fa.FlexibleLink.classic(input_type="amps")
    with pytest.raises(ParameterError, match=r"resistance = 0 is invalid"):
        fa.FlexibleLink.classic(input_type="voltage", resistance=0.0)


def test_chain_input_delay_shifts_the_records_by_whole_periods() -> None:
    """`input_delay = 3` on a chain (`control_every = 2`): the input record is the undelayed
    one shifted by 6 samples, zero before, and from rest at the hanging equilibrium (which
    zero input keeps exactly) so are the states, bit for bit."""
    d, every, steps = 3, 2, 300
    cmd = 0.8 * np.sin(0.05 * np.arange(steps // every))[:, None]
    kw = dict(dt=0.005, steps=steps, control_every=every)
    x0 = np.zeros(_chain().nx)
    plain = fa.rollout(_chain(), C.OpenLoop(np.hstack([cmd, -cmd])), x0, **kw)
    late = fa.PlanarChain(_chain().links, input_delay=d)
    res = fa.rollout(late, C.OpenLoop(np.hstack([cmd, -cmd])), x0, **kw)
    shift = d * every
    assert np.all(res.u[0, :shift] == 0.0)
    np.testing.assert_array_equal(res.u[0, shift:-1], plain.u[0, : -shift - 1])
    np.testing.assert_array_equal(res.x[0, shift:], plain.x[0, : steps + 1 - shift])
