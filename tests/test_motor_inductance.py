"""The two-link arm's motor currents as states (`inductance`, `x = [q, qdot, i]`): closed
forms, the algebraic-current model as `L -> 0`, the power balance with `R i^2`, the exact
linearization, LQR on every state, the laws that refuse, and the results' labels."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm as fa
from flexarm.controllers import (
    CollocatedPFL,
    ComputedTorque,
    EnergySwingUp,
    OpenLoop,
    SeedBackstepping,
    StateFeedback,
)
from flexarm.errors import ParameterError
from flexarm.results import read_results

# The algebraic-current motor test of tests/test_real_arms.py: a horizontal arm driven at the
# shoulder through gear 5, K_t = K_e = 0.2, R = 1 ohm, b1 = 0.2 N m s/rad.
MOTOR = dict(input_type="voltage", gear=(5.0, 1.0), torque_constant=(0.2, 0.1),
             back_emf=(0.2, 0.1), resistance=(1.0, 1.0))  # fmt: skip


def shoulder_arm(inductance: float, **changes: object) -> fa.TwoLinkArm:
    params = dict(gravity=(0.0, 0.0), actuated=(True, False), b1=0.2, b2=0.5, **MOTOR)
    params.update(changes)
    return fa.TwoLinkArm.spong1995(inductance=(inductance, 0.0), **params)


def run(model: fa.TwoLinkArm, x0: np.ndarray, volts: float, dt: float, steps: int, **kw: object):
    return fa.rollout(model, OpenLoop(np.full((steps, 1), volts)), x0, dt=dt, steps=steps, **kw)


def test_state_and_labels() -> None:
    arm = shoulder_arm(0.01)
    assert (arm.nq, arm.nu, arm.nx) == (2, 1, 5)
    assert arm.state_names() == ["theta1", "theta2", "dtheta1", "dtheta2", "i1"]
    assert arm.upright().shape == (5,) and arm.upright()[0] == math.pi
    assert shoulder_arm(0.0).nx == 4
    acro = fa.Acrobot.spong1995(input_type="voltage", inductance=(0.0, 0.01))
    assert acro.state_names()[-1] == "i2"


def test_electrical_step_response_of_a_clamped_rotor() -> None:
    """K_e = 0 decouples the winding from the motion exactly (no back-EMF, as with the rotor
    clamped): i(t) = V/R (1 - exp(-t R/L)). L/R = 10 ms, dt = 0.1 ms: RK4 to 1e-9 A (local
    error (dt/tau)^5/120 of V/R per step), the Rosenbrock method (order 3) to 1e-6 A,
    Dormand-Prince to its tolerance."""
    arm = shoulder_arm(0.01, back_emf=(0.0, 0.1))
    t = np.arange(301) * 1e-4
    exact = 6.0 * (1.0 - np.exp(-t / 0.01))
    for integrator, tol in (("rk4", 1e-9), ("rosenbrock", 1e-6), ("dopri5", 1e-7)):
        res = run(arm, np.zeros(5), 6.0, 1e-4, 300, integrator=integrator, rtol=1e-10,
                  atol=1e-12)  # fmt: skip
        err = np.abs(res.x[0, :, 4] - exact).max()
        print(f"{integrator}: max |i - V/R (1 - exp(-tR/L))| = {err:.2e} A")
        assert err < tol


def test_steady_state_equals_the_algebraic_model() -> None:
    """At 6 V both settle at qdot = n K_t V / (R b + n^2 K_t K_e) = 5 rad/s; the current state
    equals the algebraic current (V - K_e n qdot)/R = 1 A (60 s at 10 ms, transient < 1e-6)."""
    inductive = run(shoulder_arm(0.05), np.zeros(5), 6.0, 0.01, 6000)
    algebraic = run(shoulder_arm(0.0), np.zeros(4), 6.0, 0.01, 6000)
    w_exact = 5 * 0.2 * 6.0 / (0.2 + 25 * 0.2 * 0.2)
    x = inductive.x[0, -1]
    assert x[2] == pytest.approx(w_exact, rel=1e-6)
    assert x[4] == pytest.approx(1.0, rel=1e-6)
    assert x[2] == pytest.approx(algebraic.x[0, -1, 2], rel=1e-6)


def test_converges_to_the_algebraic_model_at_first_order_in_l() -> None:
    """The current lags the algebraic one by about L/R, so the motion differs by O(L):
    halving L halves the gap (ratio within 0.1 of 2) on a Pendubot swinging under gravity
    for 0.5 s. dt = 0.1 ms resolves L/R >= 0.5 ms (RK4 is stable for dt < 2.78 L/R)."""
    kw = dict(input_type="voltage", torque_constant=(0.5, 0.5), back_emf=(0.5, 0.5),
              resistance=(2.0, 2.0), b1=0.05, b2=0.05)  # fmt: skip
    x0 = np.array([0.3, -0.2, 0.0, 0.0])
    ref = run(fa.Pendubot.spong1995(**kw), x0, 4.0, 1e-4, 5000).x[0, :, :4]

    def gap(inductance: float) -> float:
        arm = fa.Pendubot.spong1995(inductance=(inductance, 0.0), **kw)
        i0 = 4.0 / 2.0  # the algebraic current at rest
        res = run(arm, np.r_[x0, i0], 4.0, 1e-4, 5000)
        return float(np.abs(res.x[0, :, :4] - ref).max())

    g1, g2 = gap(2e-3), gap(1e-3)
    print(f"gap at L = 2 mH: {g1:.3e}, 1 mH: {g2:.3e}, ratio {g1 / g2:.3f}")
    assert g1 / g2 == pytest.approx(2.0, abs=0.1)


def test_power_balance_with_the_winding() -> None:
    """dE/dt = sum V i - P_d with E including 1/2 L i^2 (in the kinetic part) and P_d the
    friction plus R i^2: central difference along xdot (h = 1e-5: error ~1e-10), 1e-7
    relative."""
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), b1=0.1, b2=0.05,
                                  inductance=(0.02, 0.005), **MOTOR)  # fmt: skip
    x, u, h = np.array([0.4, -0.3, 1.2, -0.7, 0.8, -1.5]), np.array([3.0, -2.0]), 1e-5
    xdot = arm.forward_dynamics(x, u)
    de = (sum(arm.energy(x + h * xdot)) - sum(arm.energy(x - h * xdot))) / (2 * h)
    p_d = 0.1 * 1.2**2 + 0.05 * 0.7**2 + 1.0 * 0.8**2 + 1.0 * 1.5**2
    assert arm.dissipated_power(x) == pytest.approx(p_d, rel=1e-14)
    assert de == pytest.approx(u @ x[4:] - p_d, rel=1e-7)
    kinetic_mech = arm.energy(np.r_[x[:4], 0.0, 0.0])[0]
    magnetic = 0.5 * 0.02 * 0.8**2 + 0.5 * 0.005 * 1.5**2
    assert arm.energy(x)[0] == pytest.approx(kinetic_mech + magnetic, rel=1e-14)


def test_energy_is_recorded_with_the_currents() -> None:
    arm = shoulder_arm(0.01)
    res = run(arm, np.array([0.1, 0.2, 0.0, 0.0, 0.5]), 3.0, 1e-3, 50, outputs=["energy"])
    for k in (0, 25, 50):
        assert tuple(res.y[0, k]) == arm.energy(res.x[0, k])


def test_linearization_matches_central_differences() -> None:
    """Exact A (5, 5), B (5, 1) against central differences of forward_dynamics (step 1e-6),
    1e-7 relative to the largest entry; the voltage drives the current only (1/L)."""
    arm = shoulder_arm(0.01)
    x, u = np.array([0.3, -0.5, 1.1, 0.4, 0.7]), np.array([2.5])
    A, B = arm.linearization(x, u)
    h = 1e-6
    f = arm.forward_dynamics
    fd_a = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(5)])
    fd_b = (arm.forward_dynamics(x, u + h) - arm.forward_dynamics(x, u - h)) / (2 * h)
    scale = np.abs(A).max()
    np.testing.assert_allclose(A, fd_a, atol=1e-7 * scale, rtol=0)
    np.testing.assert_allclose(B[:, 0], fd_b, atol=1e-7 * scale, rtol=0)
    assert B[4, 0] == 1.0 / 0.01 and not B[:4].any()
    assert arm.output_jacobian(x, "tip_position").shape == (2, 5)


def test_lqr_on_every_state_balances_the_acrobot_with_inductance() -> None:
    """LQR on the full linearization (5 states: the elbow current too) catches the Acrobot
    near the upright and holds it: a 0.05 rad shoulder error returns below 1e-6 rad in 10 s."""
    acro = fa.Acrobot.spong1995(input_type="voltage", torque_constant=(0.5, 0.5),
                                back_emf=(0.5, 0.5), resistance=(1.0, 1.0),
                                inductance=(0.0, 0.005))  # fmt: skip
    x_up = acro.upright()
    ctrl = StateFeedback.lqr(acro, x_up, np.diag([10, 10, 1, 1, 0.01]), np.array([[0.01]]))
    assert ctrl.K.shape == (1, 5)
    x0 = x_up + np.array([0.05, -0.03, 0.0, 0.0, 0.0])
    res = fa.rollout(acro, ctrl, x0, dt=1e-3, steps=10_000)
    err = np.abs(res.x[0, -1, :4] - x_up[:4]).max()
    print(f"LQR with inductance: |x - x_up| = {err:.2e} after 10 s")
    assert res.status[0] == "ok" and err < 1e-6


@pytest.mark.parametrize(
    "make",
    [
        lambda m: CollocatedPFL(np.pi, 1.0, 1.0).build(m),
        lambda m: EnergySwingUp().build(m),
        lambda m: SeedBackstepping().build(m),
    ],
)
def test_model_based_laws_refuse_current_states(make) -> None:  # type: ignore[no-untyped-def]
    acro = fa.Acrobot.spong1995(input_type="voltage", inductance=(0.0, 0.01))
    with pytest.raises(
        ParameterError, match=r"inductance = \[0\.0, 0\.01\] is invalid: .*x = \[q, qdot\]"
    ):
        make(acro)


def test_computed_torque_refuses_current_states() -> None:
    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), inductance=(0.01, 0.01), **MOTOR)
    with pytest.raises(ParameterError, match=r"inductance = \[0\.01, 0\.01\]"):
        ComputedTorque(np.zeros(2), 1.0, 1.0).build(arm)


def test_zero_inductance_is_the_algebraic_model_bit_for_bit() -> None:
    plain = fa.TwoLinkArm.spong1995(actuated=(True, False), **MOTOR)
    zero = fa.TwoLinkArm.spong1995(actuated=(True, False), inductance=(0.0, 0.0), **MOTOR)
    x0 = np.array([0.2, -0.1, 0.0, 0.0])
    a = run(plain, x0, 3.0, 1e-3, 500, integrator="rosenbrock")
    b = run(zero, x0, 3.0, 1e-3, 500, integrator="rosenbrock")
    assert np.array_equal(a.x, b.x)


def test_parameters_are_checked() -> None:
    with pytest.raises(
        ParameterError,
        match=r"inductance\[1\] = 0.01 is invalid: expected 0 with input_type = 'torque'",
    ):
        fa.Acrobot.spong1995(inductance=(0.0, 0.01))
    with pytest.raises(ParameterError, match=r"inductance\[1\] = -1 is invalid"):
        fa.Acrobot(input_type="voltage", inductance=(0.0, -1.0))
    with pytest.raises(ParameterError, match=r"inductance\[0\] = 0 is invalid: expected > 0"):
        fa.TwoLinkArm(actuated=(True, True), input_type="voltage", inductance=(0.0, 0.01))


def test_results_file_keeps_the_state_size(tmp_path) -> None:  # type: ignore[no-untyped-def]
    arm = shoulder_arm(0.01)
    res = run(arm, np.zeros(5), 3.0, 1e-3, 20)
    path = tmp_path / "inductive.npz"
    res.save(path)
    arrays, metadata = read_results(path)
    assert metadata["model"]["nx"] == 5 and arrays["x"].shape[2] == 5
    assert metadata["model"]["state_names"][-1] == "i1"


def test_relative_degree_grows_by_one_through_the_winding() -> None:
    """The shoulder angle of a voltage-driven Pendubot has relative degree 2 with an algebraic
    current (`d^2 theta1/dt^2` has `(M^-1)_11 n K_t / R` per volt) and 3 with the current a
    state (`d^3 theta1/dt^3` has `(M^-1)_11 n K_t / L`): the decoupling coefficients differ by
    `R / L` = 100 (the third-order one is a finite difference: 1e-6 relative)."""
    from flexarm.analysis.relative_degree import relative_degree_at

    x = np.array([0.3, 0.0, 0.2, 0.0])
    rd = {}
    for inductance in (0.0, 0.01):
        arm = fa.Pendubot.spong1995(input_type="voltage", inductance=(inductance, 0.0))
        xx = np.r_[x, np.zeros(arm.nx - 4)]
        rd[inductance] = relative_degree_at(arm, xx, "joint", weights=[[1.0, 0.0]])
    assert rd[0.0].orders == (2,) and rd[0.01].orders == (3,)
    ratio = rd[0.01].decoupling_matrix[0, 0] / rd[0.0].decoupling_matrix[0, 0]
    assert ratio == pytest.approx(1.0 / 0.01, rel=1e-6)


def test_generalized_force_disturbances_refuse_current_states() -> None:
    """The coordinate channel adds `M^-1 f` to `qdd` with `f` sized `nq` from `x = [q, qdot]`:
    refused with the model parameter named, rather than misplaced on a current."""
    from flexarm import controllers as C

    arm = fa.TwoLinkArm.spong1995(actuated=(True, True), inductance=(0.01, 0.01), **MOTOR)
    ctrl = C.Disturbed(C.ZeroInput(), [C.Step(0.0, 0.1, 1, "coordinate")])
    with pytest.raises(ParameterError, match=r"inductance = \[0\.01, 0\.01\] .*channel 2"):
        fa.rollout(arm, ctrl, np.zeros(arm.nx), dt=1e-3, steps=10)
    # Input disturbances (channel 0) act on the voltage, as for any model.
    ok = C.Disturbed(C.ZeroInput(), [C.Step(0.0, 0.1, 1, "input")])
    assert fa.rollout(arm, ok, np.zeros(arm.nx), dt=1e-4, steps=10).status[0] == "ok"


@pytest.mark.parametrize("integrator", ["rk4", "rosenbrock", "semi_implicit_euler"])
def test_simulator_steps_the_current_as_rollout_does(integrator: str) -> None:
    """`Simulator.step` with inputs u_k gives the states of `fa.rollout` under the same
    open-loop inputs bit for bit, the current state included."""
    arm = shoulder_arm(0.01)
    x0 = np.array([[0.1, -0.2, 0.0, 0.0, 0.0], [0.3, 0.1, 0.5, -0.2, 1.0]])
    volts = np.linspace(-3.0, 6.0, 40)
    sim = fa.Simulator(arm, x0, dt=1e-4, control_every=5, integrator=integrator)
    for v in volts:
        sim.step(np.full((2, 1), v))
    res = fa.rollout(arm, OpenLoop(np.repeat(volts, 5)[:, None]), x0, dt=1e-4, steps=200,
                     integrator=integrator)  # fmt: skip
    assert np.array_equal(np.asarray(sim.state), res.x_final)
