"""Real arms (issue 12), the rest of the per-joint drive layer: the winding current as a state
(`inductance`) on the flexible link's hub, the planar chain's joints and the flexible-joint
arm's motors; motor-side Coulomb/Stribeck friction on the flexible-joint arm; the refusal of
queries where `exact_kinematics` has no real value; the CLI's input unit. Each test checks a
closed form, a conservation law or a second path (the Rust side: `drive_inductance.rs`)."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C
from flexarm.cli import metrics as mx
from flexarm.results import model_from_parameters, model_metadata

# The lab bench of test_real_arms_extras.py: gear 5, K_t = K_e = 0.2, R = 1 ohm.
MOTOR = dict(input_type="voltage", gear=5.0, torque_constant=0.2, back_emf=0.2, resistance=1.0)
BENCH = dict(gravity=(0.0, 0.0), damping_ratio=0.2)
MODELS = ["flexible_link", "planar_chain", "flexible_joint_arm"]


def _bench(model: str, inductance: float, **motor: object) -> tuple[fa.Model, int, float]:
    """The horizontal bench `model` with winding `inductance` (H), the coordinate the motor
    turns, and the viscous friction it carries at a steady speed (N m s/rad)."""
    drive = {**MOTOR, **motor, "inductance": inductance}
    if model == "flexible_link":
        return fa.FlexibleLink.classic(hub_friction=0.05, **BENCH, **drive), 0, 0.05
    settings = {k: drive.pop(k) for k in ("input_type",)}
    link = fa.Link.rigid(1.0, 0.5, joint_friction=0.05, **drive)
    if model == "planar_chain":
        return fa.PlanarChain([link], gravity=(0.0, 0.0), **settings), 0, 0.05
    joint = fa.ElasticJoint(motor_inertia=0.02, stiffness=50.0, damping=0.5, motor_friction=0.01)
    arm = fa.FlexibleJointArm([link], [joint], (0.0, 0.0), **settings)
    return arm, 1, 0.05 + 0.01  # both frictions load the motor through the spring


@pytest.mark.parametrize("model", MODELS)
def test_current_state_and_its_name(model: str) -> None:
    """`L > 0` adds one state after the velocities, named `i1` as on the two-link arm; L = 0
    is the algebraic model (no state)."""
    arm, _, _ = _bench(model, 0.01)
    plain, _, _ = _bench(model, 0.0)
    assert arm.nx == 2 * arm.nq + 1 and plain.nx == 2 * plain.nq
    assert arm.state_names()[-1] == "i1"
    assert arm.state_names()[:-1] == plain.state_names()


@pytest.mark.parametrize("model", MODELS)
def test_clamped_rotor_step_response(model: str) -> None:
    """K_e = 0 decouples the winding: `i = V/R (1 - exp(-t R/L))`. L/R = 10 ms, RK4 at
    0.1 ms for 30 ms: local error (dt R/L)^5 / 120 of V/R a step, so 1e-9 A."""
    arm, _, _ = _bench(model, 0.01, back_emf=0.0)
    res = fa.rollout(arm, C.OpenLoop(np.full((300, 1), 6.0)), np.zeros(arm.nx), dt=1e-4,
                     steps=300)  # fmt: skip
    exact = 6.0 * (1.0 - np.exp(-0.03 / 0.01))
    assert abs(res.x_final[0, -1] - exact) < 1e-9


@pytest.mark.parametrize("model", MODELS)
def test_steady_state_is_the_bench_closed_form(model: str) -> None:
    """6 V settles to `qdot = n K_t V / (R b + n^2 K_t K_e)` and `i = (V - K_e n qdot) / R`,
    as without the winding state (L = 5 ms; RK4 at 1 ms, 20 s: the slowest time constant is
    about 0.5 s): 1e-6 relative."""
    arm, m, b = _bench(model, 0.005)
    steps = 20000
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), 6.0)), np.zeros(arm.nx), dt=1e-3,
                     steps=steps)  # fmt: skip
    x = res.x_final[0]
    w = 5 * 0.2 * 6.0 / (1.0 * b + 25 * 0.2 * 0.2)
    assert x[arm.nq + m] == pytest.approx(w, rel=1e-6)
    assert x[-1] == pytest.approx((6.0 - 0.2 * 5 * w) / 1.0, abs=1e-6)


@pytest.mark.parametrize("model", MODELS)
def test_power_balance_with_the_winding(model: str) -> None:
    """Central difference of `E` (with `1/2 L i^2`) along the flow against `V i - P_d`
    (`P_d` with `R i^2` and, as K_e != K_t here, the conversion mismatch): step 1e-6 s, so
    truncation and rounding stay below 1e-7 relative."""
    arm, _, _ = _bench(model, 0.02, back_emf=0.15)
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.05, 0.05, arm.nx)  # modal coordinates inside the small-deflection range
    x[-1] = 0.8
    u = np.array([3.0])
    h = 1e-6
    xdot = arm.forward_dynamics(x, u)
    de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
    assert de == pytest.approx(u[0] * x[-1] - arm.dissipated_power(x), rel=1e-7)


@pytest.mark.parametrize("model", MODELS)
def test_linearization_against_central_differences(model: str) -> None:
    """Exact `A, B` (dual numbers) against central differences of `forward_dynamics` (step
    1e-6), 1e-7 of the largest entry; `B` is `1/L` on the current only."""
    arm, _, _ = _bench(model, 0.01)
    rng = np.random.default_rng(7)
    x, u = rng.uniform(-0.05, 0.05, arm.nx), np.array([2.5])
    x[-1] = 0.7
    a, b = arm.linearization(x, u)
    h = 1e-6
    f = arm.forward_dynamics
    fd_a = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(arm.nx)])
    fd_b = (arm.forward_dynamics(x, u + h) - arm.forward_dynamics(x, u - h)) / (2 * h)
    np.testing.assert_allclose(a, fd_a, rtol=0, atol=1e-7 * np.abs(a).max())
    np.testing.assert_allclose(b[:, 0], fd_b, rtol=0, atol=1e-7 * np.abs(a).max())
    assert b[-1, 0] == 1.0 / 0.01 and not b[:-1].any()


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("integrator", ["rk4", "rosenbrock", "semi_implicit_euler"])
def test_simulator_and_batch_equal_single_rollouts(model: str, integrator: str) -> None:
    """`Simulator.step` under inputs u_k, a batch of two rollouts (the scalar path: the SIMD
    lanes stay off with a winding state) and each rollout alone give the same bits."""
    arm, _, _ = _bench(model, 0.01)
    x0 = np.zeros((2, arm.nx))
    x0[1, 0], x0[1, -1] = 0.3, 1.0
    volts = np.linspace(-3.0, 6.0, 40)
    sim = fa.Simulator(arm, x0, dt=1e-4, control_every=5, integrator=integrator)
    for v in volts:
        sim.step(np.full((2, 1), v))
    ctrl = C.OpenLoop(np.repeat(volts, 5)[:, None])
    res = fa.rollout(arm, ctrl, x0, dt=1e-4, steps=200, integrator=integrator)
    assert np.array_equal(np.asarray(sim.state), res.x_final)
    for k in range(2):
        one = fa.rollout(arm, ctrl, x0[k], dt=1e-4, steps=200, integrator=integrator)
        assert np.array_equal(one.x_final[0], res.x_final[k])


@pytest.mark.parametrize("model", MODELS)
def test_rosenbrock_steps_a_stiff_winding_where_rk4_fails(model: str) -> None:
    """L/R = 1e-5 s at dt = 2 ms: RK4 (stable below dt = 2.78 L/R) blows up; Rosenbrock
    (exact Jacobian) reaches the bench's steady state, exact at a fixed point: 1e-6."""
    arm, m, b = _bench(model, 1e-5)
    steps = 10000
    ctrl = C.OpenLoop(np.full((steps, 1), 6.0))
    rk4 = fa.rollout(arm, ctrl, np.zeros(arm.nx), dt=2e-3, steps=200)
    assert rk4.status[0] != "ok"
    res = fa.rollout(arm, ctrl, np.zeros(arm.nx), dt=2e-3, steps=steps, integrator="rosenbrock")
    w = 5 * 0.2 * 6.0 / (1.0 * b + 25 * 0.2 * 0.2)
    assert res.x_final[0, arm.nq + m] == pytest.approx(w, rel=1e-6)


def test_equilibrium_solves_for_the_current() -> None:
    """A pendulum chain link held by 0.5 V: at rest `i = V / R = 0.5 A` and
    `m g l_c sin q = n K_t i` (0.5 N m against 2.4525 N m at 90 degrees)."""
    link = fa.Link.rigid(1.0, 0.5, inductance=0.01, **{k: v for k, v in MOTOR.items()
                                                        if k != "input_type"})  # fmt: skip
    chain = fa.PlanarChain([link], input_type="voltage")
    x = fa.analysis.equilibrium(chain, [0.1], u=0.5)
    assert x[-1] == pytest.approx(0.5, abs=1e-12)
    assert x[0] == pytest.approx(np.arcsin(0.5 / (9.81 * 0.25)), abs=1e-10)


def test_inductance_needs_a_voltage_motor_on_every_input() -> None:
    """The field is named: torque input has no winding; a mix of states and algebraic
    currents is refused."""
    with pytest.raises(ValueError, match="inductance.*input_type = 'voltage'"):
        fa.FlexibleLink.classic(inductance=0.01)
    drive = {k: v for k, v in MOTOR.items() if k != "input_type"}
    links = [fa.Link.rigid(1.0, 0.5, inductance=0.01, **drive), fa.Link.rigid(1.0, 0.5, **drive)]
    with pytest.raises(ValueError, match=r"links\[1\]\.inductance = 0"):
        fa.PlanarChain(links, input_type="voltage")


# ---------------------------------------------------------------------------------------------
# Motor-side Coulomb/Stribeck friction on the flexible-joint arm.

MOTOR_FRICTION = dict(motor_coulomb=0.5, motor_stribeck=0.3, motor_stribeck_velocity=0.1)


def _fja_motor_friction(**joint: float) -> fa.FlexibleJointArm:
    j = fa.ElasticJoint(motor_inertia=0.02, stiffness=50.0, damping=0.5, **joint)
    return fa.FlexibleJointArm([fa.Link.rigid(1.0, 0.5)], [j], (0.0, 0.0))


def test_motor_friction_acts_on_the_motor_angle() -> None:
    """`h` grows by `(F_c + F_s exp(-(v/v_s)^2)) tanh(v/eps)` at the motor angle only (1e-12),
    and the power balance holds with it (central difference, 1e-7)."""
    plain, rough = _fja_motor_friction(), _fja_motor_friction(**MOTOR_FRICTION)
    q, qd = np.array([0.2, 0.1]), np.array([0.3, 0.04])
    added = rough.bias(q, qd) - plain.bias(q, qd)
    v = qd[1]
    expect = (0.5 + 0.3 * np.exp(-((v / 0.1) ** 2))) * np.tanh(v / 1e-3)
    np.testing.assert_allclose(added, [0.0, expect], rtol=1e-12, atol=1e-15)
    x, u, h = np.concatenate([q, qd]), np.array([0.7]), 1e-6
    xdot = rough.forward_dynamics(x, u)
    de = (sum(rough.energy(x + h * xdot)) - sum(rough.energy(x - h * xdot))) / (2 * h)
    power = qd[1] * u[0] - rough.dissipated_power(x)
    assert rough.dissipated_power(x) > plain.dissipated_power(x)
    assert de == pytest.approx(power, rel=1e-7)


def test_motor_holds_below_breakaway() -> None:
    """0.2 N m on a motor with breakaway 0.8 N m (`eps = 1e-3 rad/s`): it creeps at the
    regularisation's closed form `v = eps atanh(tau / (F_c + F_s exp(-(v/v_s)^2)))`
    (2.6e-4 rad/s; the spring, stretched by the link's inertia only while it accelerates, then
    carries no torque), so it moves less than `v T` in `T = 4 s`, final speed within 1 %. At
    1.2 times breakaway it slides. Rosenbrock at 1 ms (the friction is stiff at rest)."""
    arm = _fja_motor_friction(**MOTOR_FRICTION)
    steps, dt, hold = 4000, 1e-3, 0.2
    v = 1e-3 * np.arctanh(hold / 0.8)
    for _ in range(50):  # fixed point with the Stribeck term (v << v_s)
        v = 1e-3 * np.arctanh(hold / (0.5 + 0.3 * np.exp(-((v / 0.1) ** 2))))
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), hold)), np.zeros(arm.nx), dt=dt,
                     steps=steps, integrator="rosenbrock")  # fmt: skip
    x = res.x_final[0]
    print(f"motor creep: q2(4 s) = {x[1]:.3e} rad, v = {x[3]:.4e} ({v:.4e})")
    assert 0 < x[1] <= v * dt * steps
    assert x[3] == pytest.approx(v, rel=0.01)
    res = fa.rollout(arm, C.OpenLoop(np.full((steps, 1), 1.2 * 0.8)), np.zeros(arm.nx),
                     dt=dt, steps=steps, integrator="rosenbrock")  # fmt: skip
    assert res.x_final[0, 1] > 0.05


def test_motor_friction_values_are_checked() -> None:
    with pytest.raises(ValueError, match=r"joints\[0\]\.motor_coulomb = -1"):
        _fja_motor_friction(motor_coulomb=-1.0)


# ---------------------------------------------------------------------------------------------
# Queries where the exact kinematics has no real value.


def test_exact_kinematics_queries_refuse_slopes_beyond_one() -> None:
    """A modal state with a beam slope |w'| >= 1 (the first mode's tip slope is 1.5 rad/m
    per metre of amplitude or so: an amplitude of 10 m is far beyond) gives a ValueError
    naming the state and the limit instead of NaN, for single and batch queries; a small
    deflection is answered."""
    link = fa.FlexibleLink.classic(second_order=True, exact_kinematics=True)
    q = np.zeros(link.nq)
    q[1] = 10.0
    x = np.concatenate([q, np.zeros(link.nq)])
    for query in (lambda: link.mass_matrix(q), lambda: link.energy(x),
                  lambda: link.forward_dynamics(x, [0.0]), lambda: link.linearization(x, [0.0]),
                  lambda: link.native.mass_matrix_batch(q[None, :])):  # fmt: skip
        with pytest.raises(ValueError, match=r"q\[1\.\.4\]|x\[1\.\.4\]") as e:
            query()
        assert "|w'| < 1" in str(e.value)
    q[1] = 1e-3
    assert np.isfinite(link.mass_matrix(q)).all()


# ---------------------------------------------------------------------------------------------
# The CLI's input unit.


def test_input_unit_follows_the_input_type() -> None:
    """The results' metadata and the metric table label a voltage motor's inputs in V, a
    torque input in N m."""
    volts, _, _ = _bench("flexible_link", 0.0)
    assert model_metadata(volts)["input_unit"] == "V"
    assert model_metadata(fa.FlexibleLink.classic())["input_unit"] == "N m"
    rows = {r["metric"]: r["unit"] for r in mx.summarize({"peak_torque": np.ones(2)}, "V")}
    assert rows == {"peak_torque": "V"}
    assert mx.summarize({"peak_torque": np.ones(2)})[0]["unit"] == "N m"


@pytest.mark.parametrize("model", MODELS)
def test_results_rebuild_a_voltage_model_with_its_winding(model: str) -> None:
    """A results file's parameters rebuild the model with its input type and winding state
    (the chains' model-level drive settings were dropped before)."""
    arm, _, _ = _bench(model, 0.01)
    again = model_from_parameters(arm.kind, arm.native.parameters())
    assert again.nx == arm.nx and model_metadata(again)["input_unit"] == "V"
    x = np.linspace(-0.03, 0.04, arm.nx)
    assert np.array_equal(again.forward_dynamics(x, [1.5]), arm.forward_dynamics(x, [1.5]))
