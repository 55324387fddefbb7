"""Linearization against python-control's linearize and central differences."""

import control
import numpy as np
import pytest
from analysis_refmodels import LumpedBeam, SeedAcrobot

import flexarm
import flexarm.analysis as fa


def test_reference_acrobot_matches_seed_lagrangian(acrobot):
    """The fake is the seed's model: M from T, gravity = dV/dq with V measured from hanging down
    (complex-step gradient of V = -m1 g l1 cos th1 - m2 g (l1 cos th1 + l2 cos(th1 + th2)))."""
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 2)
        M = acrobot.mass_matrix(q)
        c2 = np.cos(q[1])
        assert np.allclose(M, [[12 + 8 * c2, 8 + 4 * c2], [8 + 4 * c2, 8]], rtol=0, atol=1e-13)

        def V(qq):
            return -8 * 10 * 0.5 * np.cos(qq[0]) - 8 * 10 * (
                0.5 * np.cos(qq[0]) + np.cos(qq[0] + qq[1])
            )

        grad = np.array([np.imag(V(q + 1j * 1e-30 * e)) / 1e-30 for e in np.eye(2)])
        assert np.allclose(acrobot.bias(q, np.zeros(2)), grad, rtol=0, atol=1e-12)


def _central_jacobians(model, x, u, h=1e-6):
    A = np.empty((model.nx, model.nx))
    B = np.empty((model.nx, model.nu))
    for k in range(model.nx):
        d = np.zeros(model.nx)
        d[k] = h
        A[:, k] = (model.forward_dynamics(x + d, u) - model.forward_dynamics(x - d, u)) / (2 * h)
    for k in range(model.nu):
        d = np.zeros(model.nu)
        d[k] = h
        B[:, k] = (model.forward_dynamics(x, u + d) - model.forward_dynamics(x, u - d)) / (2 * h)
    return A, B


def _rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


@pytest.mark.parametrize("x", [np.array([np.pi, 0.0, 0.0, 0.0]), np.array([0.3, -1.1, 0.7, -0.4])])
def test_linearize_matches_control_and_central_differences(acrobot, x):
    u = np.array([0.37])
    sys = fa.linearize(acrobot, x, u, outputs=["joint", "tip_position"])
    assert isinstance(sys, control.StateSpace)
    # central differences, h = 1e-6: truncation ~h^2 |f'''| ~ 1e-10, rounding ~1e-16 |f| / h
    # ~ 1e-9 -> 1e-6 relative has three orders of margin
    A_cd, B_cd = _central_jacobians(acrobot, x, u)
    assert _rel(sys.A, A_cd) < 1e-6 and _rel(sys.B, B_cd) < 1e-6
    # python-control's linearize uses forward differences: truncation ~eps/2 |f''| and
    # rounding ~eps_mach |f| / eps; eps = 1e-7 balances them at ~5e-8 relative (measured
    # 5.2e-8 worst at the off-equilibrium point), 20x inside 1e-6
    nl = fa.nonlinear_iosystem(acrobot, outputs=["joint", "tip_position"])
    lin = control.linearize(nl, x, u, eps=1e-7)
    for ours, theirs in ((sys.A, lin.A), (sys.B, lin.B), (sys.C, lin.C)):
        assert _rel(ours, theirs) < 1e-6
    assert np.all(sys.D == 0) and np.allclose(lin.D, 0, atol=1e-7)


def test_linearize_names_and_aliases(acrobot, x_up):
    sys = fa.linearize(acrobot, x_up, u=0.0, outputs=["joint:0", "tip_position"])
    assert sys.state_labels == ["theta1", "theta2", "dtheta1", "dtheta2"]
    assert sys.input_labels == ["tau2"]
    assert sys.output_labels == ["theta1", "tip_x", "tip_y"]
    full = fa.linearize(acrobot, x_up)
    assert np.array_equal(full.C, np.eye(4)) and full.output_labels == full.state_labels
    # "point:0.5" would be an invalid python-control signal name ('.'): sanitized
    b = fa.linearize(LumpedBeam(), np.zeros(6), outputs=["point:0.5", "joint"])
    assert b.output_labels == ["point:0_5", "joint"]
    # the seed's upright A matrix: qdd = M^-1 (-K dq + B du), M = [[20, 12], [12, 8]],
    # K = dh/dq = [[-160, -80], [-80, -80]]
    M = np.array([[20.0, 12.0], [12.0, 8.0]])
    K = np.array([[-160.0, -80.0], [-80.0, -80.0]])
    assert np.allclose(full.A[2:, :2], -np.linalg.solve(M, K), atol=1e-12)
    assert np.allclose(full.B[2:, 0], np.linalg.solve(M, [0.0, 1.0]), atol=1e-14)


def test_combine_outputs_absolute_angle(acrobot, x_up):
    sys = fa.combine_outputs(fa.linearize(acrobot, x_up, outputs="joint"), [[1.0, 1.0]], ["phi2"])
    assert np.allclose(sys.C, [[1, 1, 0, 0]]) and sys.output_labels == ["phi2"]
    with pytest.raises(ValueError):
        fa.combine_outputs(sys, [[1.0, 1.0]])


def test_equilibrium_finds_upright_and_hanging(acrobot):
    x = fa.equilibrium(acrobot, [3.0, 0.2])
    assert np.allclose(x, [np.pi, 0, 0, 0], atol=1e-10)
    x = fa.equilibrium(acrobot, [0.1, -0.2])
    assert np.allclose(x, [0, 0, 0, 0], atol=1e-10)
    # with a constant elbow torque the rest configuration shifts; check the residual directly
    x = fa.equilibrium(acrobot, [0.1, 0.2], u=5.0)
    assert np.max(np.abs(acrobot.forward_dynamics(x, [5.0]))) < 1e-10


def test_equilibrium_failure_is_reported():
    class NoRest(SeedAcrobot):  # constant drift: qdd never vanishes
        def bias(self, q, qd):
            return super().bias(q, qd) * 0 + np.array([1.0, 0.0])

    with pytest.raises(RuntimeError):
        fa.equilibrium(NoRest(), [0.0, 0.0])


def test_nonlinear_iosystem_simulates(acrobot):
    nl = fa.nonlinear_iosystem(acrobot, outputs="tip_position")
    t = np.linspace(0, 0.5, 51)
    x0 = [0.2, 0.0, 0.0, 0.0]
    res = control.input_output_response(nl, t, 0.0, x0)
    # hanging pendulum released at 0.2 rad: tip stays on a circle of radius <= l1 + l2
    assert np.all(np.hypot(res.outputs[0], res.outputs[1]) <= 1.5 + 1e-12)
    assert res.states.shape == (4, 51)
    # That bound holds for any angles; the check with teeth: the same motion from a second
    # implementation (the Rust engine's seed Acrobot, Dormand-Prince at rtol 1e-10), to the
    # accuracy of the iosystem's solve_ivp run at rtol 1e-9 (1e-6 m is ~1000x its error).
    tight = control.input_output_response(
        nl, t, 0.0, x0, solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-12}
    )
    ref = flexarm.rollout(
        flexarm.Acrobot.seed(), flexarm.controllers.ZeroInput(), x0, dt=0.01, steps=50,
        integrator="dopri5", rtol=1e-10, atol=1e-12, outputs=["tip_position"],
    )  # fmt: skip
    assert np.abs(tight.outputs.T - ref.y[0]).max() < 1e-6
    assert np.ptp(ref.y[0, :, 0]) > 0.05  # the tip does swing
