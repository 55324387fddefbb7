"""The two-link models from Python: the seed's M, C, G, gymnasium parity, exact Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm as fa


def test_seed_m_c_g_with_the_angle_shift(seed_acrobot: fa.TwoLinkArm) -> None:
    # The seed's G holds for angles phi measured from the upright (docs/design.md slip 1):
    # theta = phi + (pi, 0). M and C are unchanged by the shift.
    rng = np.random.default_rng(1)
    for _ in range(50):
        phi = rng.uniform(-math.pi, math.pi, 2)
        w = rng.uniform(-4, 4, 2)
        q = phi + [math.pi, 0.0]
        c2, s2 = math.cos(phi[1]), math.sin(phi[1])
        m_seed = np.array([[12 + 8 * c2, 8 + 4 * c2], [8 + 4 * c2, 8]])
        c_seed = np.array([-4 * w[1] * (2 * w[0] + w[1]) * s2, 4 * w[0] ** 2 * s2])
        g_seed = -80 * np.array([math.sin(phi[0]) + math.sin(phi[0] + phi[1]), math.sin(phi.sum())])
        np.testing.assert_allclose(seed_acrobot.mass_matrix(q), m_seed, atol=1e-12)
        # Terms up to ~200 N m: 1e-12 relative.
        np.testing.assert_allclose(seed_acrobot.bias(q, w), c_seed + g_seed, atol=2e-10)
        np.testing.assert_allclose(seed_acrobot.input_matrix(q), [[0.0], [1.0]])


def gymnasium_dsdt(state: np.ndarray, torque: float) -> np.ndarray:
    """gymnasium's own Acrobot-v1 right-hand side ("book" dynamics)."""
    from gymnasium.envs.classic_control.acrobot import AcrobotEnv

    env = AcrobotEnv()
    env.book_or_nips = "book"
    return np.asarray(env._dsdt(np.append(state, torque)))[:4]


def test_gymnasium_acrobot_parity() -> None:
    # gymnasium uses the same angle convention (theta1 from hanging down, theta2 relative),
    # torque on joint 2, LINK_MOI = 1 about each centre of mass.
    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(2)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-4, 4, 2)])
        tau = float(rng.uniform(-1, 1))
        ours = model.forward_dynamics(x, [tau])
        theirs = gymnasium_dsdt(x, tau)
        # Two evaluations of the same closed form in different orders: rounding only.
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)


def test_energy_zero_reference_and_sign(seed_acrobot: fa.TwoLinkArm) -> None:
    k_up, v_up = seed_acrobot.energy(seed_acrobot.upright())
    k_down, v_down = seed_acrobot.energy(seed_acrobot.hanging())
    assert k_up == 0 and k_down == 0
    # V = -(m1 lc1 + m2 l1) g cos th1 - m2 lc2 g cos(th1 + th2): +-(8*0.5 + 8*0.5 + 8*1)*10.
    assert v_up == pytest.approx(160.0)
    assert v_down == pytest.approx(-160.0)


def test_tip_position(seed_acrobot: fa.TwoLinkArm) -> None:
    np.testing.assert_allclose(
        seed_acrobot.output(seed_acrobot.upright(), "tip_position"), [0, 1.5], atol=1e-15
    )
    np.testing.assert_allclose(seed_acrobot.output(np.zeros(4), "tip_position"), [0, -1.5])
    x = np.array([math.pi / 2, 0, 0, 0])
    np.testing.assert_allclose(seed_acrobot.output(x, "tip_position"), [1.5, 0], atol=1e-15)
    np.testing.assert_allclose(seed_acrobot.output(x, "joint:1"), [0.0])


def test_linearization_matches_central_differences() -> None:
    rng = np.random.default_rng(3)
    for model in (
        fa.Acrobot.seed(),
        fa.Pendubot.spong1995(b1=0.1, b2=0.2),
        fa.TwoLinkArm.spong1995(actuated=(True, True)),
    ):
        x = rng.uniform(-2, 2, 4)
        u = rng.uniform(-1, 1, model.nu)
        a, b = model.linearization(x, u)
        h = 1e-6
        a_fd = np.column_stack(
            [
                (model.forward_dynamics(x + h * e, u) - model.forward_dynamics(x - h * e, u))
                / (2 * h)
                for e in np.eye(4)
            ]
        )
        b_fd = np.column_stack(
            [
                (model.forward_dynamics(x, u + h * e) - model.forward_dynamics(x, u - h * e))
                / (2 * h)
                for e in np.eye(model.nu)
            ]
        )
        # Central differences carry O(h^2) truncation and O(eps/h) rounding: ~1e-8 here.
        np.testing.assert_allclose(a, a_fd, atol=1e-6, rtol=1e-6)
        np.testing.assert_allclose(b, b_fd, atol=1e-6, rtol=1e-6)
        c = model.output_jacobian(x, "tip_position")
        c_fd = np.column_stack(
            [
                (model.output(x + h * e, "tip_position") - model.output(x - h * e, "tip_position"))
                / (2 * h)
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(c, c_fd, atol=1e-6)


def test_presets_and_replace() -> None:
    spong = fa.Acrobot.spong1995()
    assert spong.params.I2 == 0.33 and spong.nu == 1
    heavier = spong.replace(m2=2.0)
    assert heavier.params.m2 == 2.0 and isinstance(heavier, fa.Acrobot)
    assert fa.Pendubot.seed().input_matrix([0, 0]).ravel().tolist() == [1.0, 0.0]
    assert fa.TwoLinkArm.seed(actuated=(True, True)).nu == 2
