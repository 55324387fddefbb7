"""Real arms (issue 12): the peers' Acrobot presets, motors behind gears (reflected rotor
inertia), and the De Luca-Siciliano distal-load mode shapes of flexible chains."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import _flexpy
from flexarm.errors import ParameterError


def test_drake_preset_is_acrobot_plant_defaults() -> None:
    """Drake's `AcrobotParams` defaults: m = 1, 1 kg, l = 1, 2 m, lc = 0.5, 1 m, Ic = 0.083,
    0.33 kg m^2, b = 0.1 N m s/rad, g = 9.81 m/s^2; direct drive at the elbow."""
    p = fa.Acrobot.drake().parameters()
    expected = dict(m1=1.0, m2=1.0, l1=1.0, l2=2.0, lc1=0.5, lc2=1.0, I1=0.083, I2=0.33,
                    b1=0.1, b2=0.1)  # fmt: skip
    for name, value in expected.items():
        assert p[name] == value, name
    assert list(p["gravity"]) == [0.0, -9.81]
    assert list(p["gear"]) == [1.0, 1.0] and list(p["rotor_inertia"]) == [0.0, 0.0]
    assert list(p["actuated"]) == [False, True]
    # The "Drake's plant", built by hand, is the same model.
    by_hand = fa.Acrobot.spong1995(b1=0.1, b2=0.1, gravity=(0, -9.81))
    assert by_hand.parameters() == p


def test_dm_control_preset_numbers_and_gear() -> None:
    """dm_control's acrobot: m = 1, l = 1, lc = 0.5, I1 = 0.0955703, I2 = 0.0953037,
    b = 0.05, g = 9.81, gear 2: the input matrix is 2 e2 and M is the plain closed form."""
    arm = fa.Acrobot.dm_control()
    p = arm.parameters()
    expected = dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=0.0955703,
                    I2=0.0953037, b1=0.05, b2=0.05)  # fmt: skip
    for name, value in expected.items():
        assert p[name] == value, name
    assert list(p["gravity"]) == [0.0, -9.81]
    assert p["gear"][1] == 2.0
    np.testing.assert_array_equal(arm.input_matrix([0.3, -0.2]), [[0.0], [2.0]])
    # M by hand (module docs of flexcore::model::two_link), exact up to rounding.
    th2 = 0.7
    a2 = 1.0 * 1.0 * 0.5
    m22 = 0.0953037 + 0.25
    m11 = 0.0955703 + 0.0953037 + 0.25 + 1.0 * (1.0 + 0.25) + 2 * a2 * np.cos(th2)
    m12 = m22 + a2 * np.cos(th2)
    np.testing.assert_allclose(arm.mass_matrix([0.1, th2]), [[m11, m12], [m12, m22]],
                               rtol=1e-15, atol=1e-15)  # fmt: skip
    # A control u gives the joint torque 2 u: same acceleration as the direct drive with 2 u.
    direct = fa.Acrobot.dm_control(gear=(1.0, 1.0))
    x = [0.3, -0.4, 0.5, -0.6]
    want = direct.forward_dynamics(x, [1.4])
    np.testing.assert_allclose(arm.forward_dynamics(x, [0.7]), want, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("preset", ["drake", "dm_control"])
def test_peer_presets_are_schema_presets(preset: str) -> None:
    for cls in (fa.TwoLinkArm, fa.Acrobot, fa.Pendubot):
        assert preset in _flexpy.schema(cls._KIND)["presets"]
        assert getattr(cls, preset)().parameters() == _flexpy.preset(cls._KIND, preset)


def test_rotor_inertia_is_reflected_n_squared_on_the_diagonal() -> None:
    """Closed form: a rotor of inertia J_m behind a gear n adds n^2 J_m to M_jj only (MuJoCo's
    armature), and B = diag(n) on the actuated joints; kinetic energy includes it."""
    n, jm = (3.0, 5.0), (0.01, 0.002)
    plain = fa.TwoLinkArm.spong1995(actuated=(True, True))
    geared = fa.TwoLinkArm.spong1995(actuated=(True, True), gear=n, rotor_inertia=jm)
    q = [0.4, -1.1]
    reflected = np.diag([n[0] ** 2 * jm[0], n[1] ** 2 * jm[1]])
    np.testing.assert_allclose(geared.mass_matrix(q), plain.mass_matrix(q) + reflected,
                               rtol=1e-15, atol=1e-15)  # fmt: skip
    np.testing.assert_array_equal(geared.input_matrix(q), np.diag(n))
    x = np.array([0.4, -1.1, 0.8, -0.3])
    kinetic = 0.5 * x[2:] @ geared.mass_matrix(q) @ x[2:]
    assert geared.energy(x)[0] == pytest.approx(kinetic, rel=1e-14)
    # Power balance: dE/dt = qdot' B u - b qdot^2 (central difference along the flow).
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), gear=n, rotor_inertia=jm, b1=0.2, b2=0.1)
    u = np.array([0.3, -0.2])
    h = 1e-6
    xdot = arm.forward_dynamics(x, u)
    de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
    expected = x[2:] @ arm.input_matrix(x[:2]) @ u - arm.dissipated_power(x)
    assert de == pytest.approx(expected, rel=1e-7, abs=1e-9)


def test_gear_and_rotor_inertia_are_checked() -> None:
    with pytest.raises(ParameterError, match=r"gear\[1\] = -2"):
        fa.Acrobot.spong1995(gear=(1.0, -2.0))
    with pytest.raises(ParameterError, match=r"rotor_inertia\[0\] = -1"):
        fa.Acrobot.spong1995(rotor_inertia=(-1.0, 0.0))


def test_direct_drive_rollouts_are_unchanged_by_the_default_transmission() -> None:
    """gear = 1, rotor_inertia = 0 (the defaults) is the plain arm bit for bit, and a geared
    arm with gear 1 but the other path (no SIMD lanes) agrees to rounding."""
    arm = fa.Acrobot.spong1995()
    same = fa.Acrobot.spong1995(gear=(1.0, 1.0), rotor_inertia=(0.0, 0.0))
    x0 = np.random.default_rng(3).uniform(-0.5, 0.5, (8, 4))
    ctrl = fa.controllers.StateFeedback(np.array([[1.0, 2.0, 0.3, 0.4]]))
    a = fa.rollout(arm, ctrl, x0, dt=0.01, steps=200)
    b = fa.rollout(same, ctrl, x0, dt=0.01, steps=200)
    np.testing.assert_array_equal(a.x, b.x)
    tiny = fa.Acrobot.spong1995(rotor_inertia=(0.0, 1e-300))
    c = fa.rollout(tiny, ctrl, x0, dt=0.01, steps=200)
    np.testing.assert_allclose(c.x, a.x, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# De Luca and Siciliano (1991), two-link arm: l = 0.5 m, rho = 0.2 kg/m, EI = 1 N m^2 per link,
# hub 2 of 1 kg and 0.1 kg m^2, payload 0.1 kg and 0.0005 kg m^2. Their clamped-mass modes,
# each link carrying its whole distal load: 0.4797, 1.7966 Hz (link 1), 2.1783, 15.9145 Hz
# (link 2).

DLS_HZ = [(0.4797, 1.7966), (2.1783, 15.9145)]


def _dls_arm(boundary: str = "clamped_mass") -> fa.PlanarChain:
    """Built as a user would: hub 2's mass on link 1's tip, its rotor with link 2's joint."""
    return fa.PlanarChain(
        [fa.Link.flexible(0.5, 0.2, 1.0, modes=2, boundary=boundary, joint_inertia=0.1,
                          tip_mass=1.0),
         fa.Link.flexible(0.5, 0.2, 1.0, modes=2, boundary=boundary, joint_inertia=0.1,
                          tip_mass=0.1, tip_inertia=0.0005)],
        gravity=(0.0, 0.0),
    )  # fmt: skip


def test_chain_clamped_mass_shapes_carry_the_distal_load() -> None:
    """The published frequencies to their 4-5 printed digits (half a unit of the last
    digit)."""
    freqs = [f / (2 * np.pi) for f in _dls_arm().modal_frequencies()]
    for link, (got, want) in enumerate(zip(freqs, DLS_HZ, strict=True)):
        print(f"link {link + 1}: {got} Hz (paper {want})")
        np.testing.assert_allclose(got, want, rtol=0, atol=0.5e-4)


def test_chain_clamped_tip_mass_keeps_the_own_payload_shapes() -> None:
    """The former choice stays selectable: link 1 with only its own tip mass (1 kg) gives the
    0.77 / 22.08 Hz of the issue; link 2 (nothing beyond it) is the same either way."""
    freqs = [f / (2 * np.pi) for f in _dls_arm("clamped_tip_mass").modal_frequencies()]
    np.testing.assert_allclose(freqs[0], [0.7707, 22.081], rtol=0, atol=1e-3)
    np.testing.assert_allclose(freqs[1], DLS_HZ[1], rtol=0, atol=0.5e-4)


def test_distal_load_includes_rigid_links_beyond() -> None:
    """A rigid link beyond counts as mass and inertia about the flexible link's tip: the same
    shapes as a single flexible link with that payload (m = 0.7 kg, J = I_c + m lc^2 +
    joint inertia = 0.7 0.36 / 12 + 0.7 0.09 + 0.01)."""
    chain = fa.PlanarChain(
        [
            fa.Link.flexible(0.8, 0.5, 4.0, modes=3, boundary="clamped_mass"),
            fa.Link.rigid(0.7, 0.6, joint_inertia=0.01),
        ],
        gravity=(0.0, 0.0),
    )
    j = 0.7 * 0.36 / 12 + 0.7 * 0.09 + 0.01
    single = fa.FlexibleLink(0.8, 0.5, 4.0, modes=3, boundary="clamped_mass", tip_mass=0.7,
                             tip_inertia=j, gravity=0.0)  # fmt: skip
    np.testing.assert_allclose(chain.modal_frequencies()[0], single.modal_frequencies()[0],
                               rtol=1e-12)  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Coulomb and Stribeck friction (flexcore::model::friction):
# tau_f = (F_c + F_s exp(-(v/v_s)^2)) tanh(v/eps).

FRICTION = dict(coulomb=(0.5, 0.4), stribeck=(0.3, 0.2), stribeck_velocity=(0.1, 0.2),
                friction_smoothing=1e-3)  # fmt: skip


def test_friction_power_balance() -> None:
    """`dE/dt = qdot' B u - P_d`, `P_d` including `v tau_f(v) >= 0`, at states in the smoothing
    layer and well outside it (central difference along the flow, 1e-6 relative or 1e-8 W)."""
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), b1=0.05, **FRICTION)
    u = np.array([0.2, -0.1])
    # Step 1e-5 s: truncation O(h^2) and rounding (eps |E| / h ~ 1e-10) both below 1e-8 W.
    h = 1e-5
    for x in ([0.3, -0.2, 4e-4, -2e-4], [1.0, 0.5, 0.8, -1.5]):
        x = np.array(x)
        xdot = arm.forward_dynamics(x, u)
        de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
        viscous = 0.05 * x[2] ** 2
        friction = arm.dissipated_power(x) - viscous
        v = x[2:]
        fc, fs = np.array(FRICTION["coulomb"]), np.array(FRICTION["stribeck"])
        vs = np.array(FRICTION["stribeck_velocity"])
        tau = (fc + fs * np.exp(-((v / vs) ** 2))) * np.tanh(v / 1e-3)
        assert friction == pytest.approx(float(v @ tau), rel=1e-12)
        assert friction > 0
        expected = x[2:] @ arm.input_matrix(x[:2]) @ u - arm.dissipated_power(x)
        assert de == pytest.approx(expected, rel=1e-6, abs=1e-8)


def test_friction_holds_below_breakaway_and_slips_above() -> None:
    """A horizontal arm at rest, a constant torque on joint 1. Below breakaway (0.5 of F_c +
    F_s = 0.8 N m) it creeps at the regularisation's closed-form speed v = eps atanh(tau /
    (F_c + F_s exp(-(v/v_s)^2))) (5.5e-4 rad/s with eps = 1e-3 rad/s): moved less than v T
    over T = 2 s, final speed within 1 % of v, joint 2 (unloaded) within 1 % of that. Above
    breakaway (1.2 x) it slides (> 0.05 rad). Rosenbrock at 1 ms (the friction slope at rest
    makes RK4 need dt < 0.6 ms here)."""
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), gravity=(0.0, 0.0), **FRICTION)
    brk = 0.5 + 0.3
    steps, dt = 2000, 1e-3
    hold = 0.5 * brk
    v = 1e-3 * np.arctanh(hold / brk)
    for _ in range(50):  # fixed point with the Stribeck term (converges at once: v << v_s)
        v = 1e-3 * np.arctanh(hold / (0.5 + 0.3 * np.exp(-((v / 0.1) ** 2))))
    res = fa.rollout(arm, fa.controllers.OpenLoop(np.tile([hold, 0.0], (steps, 1))),
                     np.zeros(4), dt=dt, steps=steps, integrator="rosenbrock")  # fmt: skip
    x = res.x[0]
    print(f"creep: theta1(2 s) = {x[-1, 0]:.3e} rad, v = {x[-1, 2]:.4e} (closed form {v:.4e})")
    assert 0 < x[-1, 0] <= v * dt * steps
    assert x[-1, 2] == pytest.approx(v, rel=0.01)
    # Joint 2 only takes the reaction of the start (measured 2e-6 rad) and then stays.
    assert abs(x[-1, 1]) < 0.01 * x[-1, 0] and abs(x[-1, 3]) < 0.01 * v
    res = fa.rollout(arm, fa.controllers.OpenLoop(np.tile([1.2 * brk, 0.0], (steps, 1))),
                     np.zeros(4), dt=dt, steps=steps, integrator="rosenbrock")  # fmt: skip
    assert res.x[0, -1, 0] > 0.05  # measured 0.083 rad, 75 times the creep


def test_friction_parameters_are_checked() -> None:
    with pytest.raises(ParameterError, match=r"coulomb\[1\] = -1"):
        fa.TwoLinkArm(coulomb=(0.0, -1.0))
    with pytest.raises(ParameterError, match=r"friction_smoothing = 0"):
        fa.TwoLinkArm(coulomb=(0.1, 0.0), friction_smoothing=0.0)


# ---------------------------------------------------------------------------------------------
# Joint stops (flexcore::model::limits): one-sided spring-dampers.


def _impact(**stop: object) -> tuple[fa.TwoLinkArm, fa.RolloutResult, float]:
    """A horizontal arm (no gravity, no input) whose elbow hits an upper stop at 0.5 rad at
    2 rad/s; RK4 at 0.1 ms (contact lasts about pi sqrt(J / k) = 36 ms for k = 1e4)."""
    arm = fa.TwoLinkArm.spong1995(gravity=(0.0, 0.0), actuated=(True, True),
                                  limit_upper=(np.inf, 0.5), **stop)  # fmt: skip
    x0 = np.array([0.0, 0.45, 0.0, 2.0])
    res = fa.rollout(arm, fa.controllers.ZeroInput(), x0, dt=1e-4, steps=3000)
    return arm, res, sum(arm.energy(x0))


def test_stop_penetration_is_bounded_by_the_impact_energy() -> None:
    """Energy conservation bounds the penetration: k d^2 / 2 <= T_0 (the kinetic energy at
    impact, 2.66 J here), so d <= sqrt(2 T_0 / k) = 0.023 rad for k = 1e4 N m/rad. The
    undamped stop returns the energy (drift < 1e-5 relative) and the elbow bounces back."""
    arm, res, e0 = _impact(limit_stiffness=(1e4, 1e4))
    x = res.x[0]
    depth = x[:, 1].max() - 0.5
    bound = np.sqrt(2 * e0 / 1e4)
    print(f"stop: penetration {depth:.4g} rad, bound {bound:.4g} rad")
    assert 0 < depth <= bound
    assert x[-1, 3] < 0  # moving away from the stop
    energy = np.array([sum(arm.energy(s)) for s in x[::100]])
    # The force's kink at contact and release costs RK4 its order for one step each
    # (measured drift 1.5e-6, all of it at the two crossings).
    assert np.abs(energy / e0 - 1).max() < 1e-5


def test_damped_stop_dissipates_its_power() -> None:
    """With c = 20 N m s/rad the stop dissipates: E(t) falls by the integral of the
    dissipated power (trapezoid over the recorded 0.1 ms samples, within 1 % of the loss),
    penetration stays within the undamped bound, and the stop never pulls (the elbow leaves
    with a positive gap and speed away)."""
    arm, res, e0 = _impact(limit_stiffness=(1e4, 1e4), limit_damping=(0.0, 20.0))
    x = res.x[0]
    assert x[:, 1].max() - 0.5 <= np.sqrt(2 * e0 / 1e4)
    energy = np.array([sum(arm.energy(s)) for s in x])
    power = np.array([arm.dissipated_power(s) for s in x])
    lost = e0 - energy[-1]
    integral = np.sum(0.5 * (power[1:] + power[:-1])) * 1e-4
    assert lost > 0.05 * e0
    assert integral == pytest.approx(lost, rel=0.01)
    assert x[-1, 1] < 0.5 and x[-1, 3] < 0


def test_stops_are_checked() -> None:
    with pytest.raises(ParameterError, match=r"limit_lower\[0\], limit_upper\[0\]"):
        fa.TwoLinkArm(limit_lower=(1.0, -np.inf), limit_upper=(0.5, np.inf))
    with pytest.raises(ParameterError, match=r"limit_stiffness\[1\] = -1"):
        fa.TwoLinkArm(limit_upper=(np.inf, 1.0), limit_stiffness=(1.0, -1.0))


# ---------------------------------------------------------------------------------------------
# DC motor with voltage input (flexcore::model::motor): tau = n K_t (V - K_e n qdot) / R.

MOTOR = dict(input_type="voltage", gear=(5.0, 1.0), torque_constant=(0.2, 0.1),
             back_emf=(0.2, 0.1), resistance=(1.0, 1.0))  # fmt: skip


def test_dc_motor_steady_speed_and_current() -> None:
    """A horizontal arm turned at the shoulder by a DC motor at 6 V (n = 5, K_t = K_e = 0.2,
    R = 1 ohm, b1 = 0.2 N m s/rad): it settles to the rigid rotation at
    qdot = n K_t V / (R b1 + n^2 K_t K_e) = 5 rad/s with current i = (V - K_e n qdot) / R = 1 A,
    the current whose torque n K_t i carries the friction b1 qdot. RK4 at 10 ms for 60 s
    (slowest time constant about 4 s, so the transient is below 1e-6 of the speed)."""
    arm = fa.TwoLinkArm.spong1995(gravity=(0.0, 0.0), actuated=(True, False), b1=0.2, b2=0.5,
                                  **MOTOR)  # fmt: skip
    np.testing.assert_allclose(arm.input_matrix([0.0, 0.0]), [[5 * 0.2 / 1.0], [0.0]])
    volts, steps = 6.0, 6000
    res = fa.rollout(arm, fa.controllers.OpenLoop(np.full((steps, 1), volts)), np.zeros(4),
                     dt=0.01, steps=steps)  # fmt: skip
    w = res.x[0, -1, 2]
    w_exact = 5 * 0.2 * volts / (1.0 * 0.2 + 25 * 0.2 * 0.2)
    current = (volts - 0.2 * 5 * w) / 1.0
    print(f"motor: {w:.9f} rad/s (closed form {w_exact}), {current:.9f} A")
    assert w == pytest.approx(w_exact, rel=1e-6)
    assert current == pytest.approx(1.0, rel=1e-5)
    assert 5 * 0.2 * current == pytest.approx(0.2 * w, rel=1e-5)
    assert abs(res.x[0, -1, 1]) < 1e-6 and abs(res.x[0, -1, 3]) < 1e-6


def test_dc_motor_power_balance() -> None:
    """`dE/dt = qdot' B V - P_d` with `B = n K_t / R` and the back-EMF's `n^2 K_t K_e / R
    qdot^2` in `P_d` (central difference, 1e-6 relative)."""
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), **MOTOR)
    x, u, h = np.array([0.4, -0.3, 1.2, -0.7]), np.array([3.0, -2.0]), 1e-5
    xdot = arm.forward_dynamics(x, u)
    de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
    emf = np.array([25 * 0.04, 0.01]) * x[2:] ** 2
    assert arm.dissipated_power(x) == pytest.approx(emf.sum(), rel=1e-14)
    expected = x[2:] @ np.diag([1.0, 0.1]) @ u - emf.sum()
    assert de == pytest.approx(expected, rel=1e-6)


def test_dc_motor_parameters_are_checked() -> None:
    with pytest.raises(ParameterError, match=r"resistance\[0\] = 0"):
        fa.TwoLinkArm(input_type="voltage", resistance=(0.0, 1.0))
    with pytest.raises(ParameterError, match=r'input_type = "amps" is invalid'):
        fa.TwoLinkArm(input_type="amps")
