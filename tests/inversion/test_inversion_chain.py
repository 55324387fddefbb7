"""Nonlinear stable inversion of the two-link flexible chain (issue 16): two torques, two
absolute tip angles (non-minimum phase: zeros +30.9, +42.0 and -29.0, -39.2 rad/s).

Independent truth: the native nonlinear chain simulated open loop (RK4 at 0.1 ms) from
`x_d(-T_pre)` with the computed `u_ff` must reproduce `y_d`; the linear first iterate misses
it by the nonlinear effect the Newton iteration removes.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C
from flexarm import inversion as inv
from flexarm.errors import NumericalError, ParameterError

L1 = fa.Link.flexible(1.0, 1.0, 10.0, modes=1, joint_inertia=0.1, tip_mass=0.1,
                      damping_ratio=0.01)  # fmt: skip
L2 = fa.Link.flexible(0.8, 0.8, 6.0, modes=1, joint_inertia=0.02, tip_mass=0.1,
                      damping_ratio=0.01)  # fmt: skip
# 0.2 and -0.15 rad in 1 s: Newton's method from the linear inverse converges (measured:
# also for 0.4 and -0.3 rad, where the linear inverse misses by 0.031 rad; not for 0.6 and
# -0.5 rad, where the iterate leaves its basin and diverges).
MOVES = [inv.RestToRest(0.0, 0.2, 1.0, smoothness=3),
         inv.RestToRest(0.0, -0.15, 1.0, smoothness=3)]  # fmt: skip


def _chain_and_output():
    chain = fa.PlanarChain([L1, L2], gravity=(0.0, 0.0))
    info = chain.modal_info()
    # y1: link 1's chord angle theta1 + w1(L1)/L1; y2: link 2's chord angle in the base frame,
    # theta1 + w1'(L1) + theta2 + w2(L2)/L2 (De Luca-Siciliano: link 2 is clamped to link 1's
    # deformed tip).
    w1, s1 = info[0]["tip_deflection"][0], info[0]["tip_slope"][0]
    w2 = info[1]["tip_deflection"][0]
    Cy = np.array([[1.0, 0.0, w1 / 1.0, 0.0], [1.0, 1.0, s1, w2 / 0.8]])
    return chain, Cy


def _open_loop_error(chain, Cy, t, u, x0) -> tuple[float, float]:
    """Largest tip-angle error during the move (rad) and largest modal coordinate."""
    dt = 1e-4
    tf = np.arange(t[0], t[-1], dt)
    uf = np.stack([np.interp(tf + dt / 2, t, u[:, i]) for i in range(2)], axis=1)
    res = fa.rollout(chain, C.OpenLoop(uf), x0, dt=dt, steps=tf.size)
    tt = res.t + t[0]
    y = res.x[0, :, :4] @ Cy.T
    during = tt <= 1.0
    yd = np.stack([m(tt) for m in MOVES], axis=1)
    return float(np.max(np.abs(y[during] - yd[during]))), float(np.max(np.abs(res.x[0, :, 2:4])))


def test_newton_from_the_linear_inverse_tracks_the_nonlinear_chain() -> None:
    chain, Cy = _chain_and_output()
    nl = inv.nonlinear_stable_inversion(chain, Cy, MOVES, dt=2e-3, accuracy=1e-6, tol=1e-6)
    # Convergence: measured 6 Newton iterations, the residual from 1.8 (the linear iterate
    # in the nonlinear equations) to 9.9e-7.
    assert nl.converged and nl.iterations <= 10
    assert nl.residual <= 1e-6 and nl.initial_residual > 1e3 * nl.residual
    # The window: ln(1e6) / 30.9 rad/s = 0.447 s of pre-actuation.
    assert nl.t[0] == pytest.approx(-np.log(1e6) / 30.939, rel=1e-3)
    # Bounded, starting and ending at rest (measured 1.4e-7).
    assert np.max(np.abs(nl.x[0])) < 1e-6 and np.max(np.abs(nl.x[-1, 2:])) < 1e-6
    e_nl, modes = _open_loop_error(chain, Cy, nl.t, nl.u, nl.x[0])
    e_lin, _ = _open_loop_error(chain, Cy, nl.linear.t, nl.linear.u, nl.linear.x[0])
    # Measured 5.1e-7 rad (the 2 ms grid's linear interpolation of u) against 4.2e-3 rad for
    # the linear inverse: a factor of 8200.
    assert e_nl < 2e-6, e_nl
    assert e_lin > 1000 * e_nl, (e_lin, e_nl)
    assert modes < 0.1  # the internal (modal) state stays bounded: measured 0.025


def test_chain_inversion_rejects_a_rough_trajectory() -> None:
    chain, Cy = _chain_and_output()
    rough = [inv.RestToRest(0.0, 0.1, 1.0, smoothness=1), MOVES[1]]
    with pytest.raises(ParameterError, match=r"not smooth enough: its acceleration jumps"):
        inv.nonlinear_stable_inversion(chain, Cy, rough, dt=1e-2)


def test_a_move_beyond_newtons_reach_is_a_clear_error() -> None:
    chain, Cy = _chain_and_output()
    fast = [inv.RestToRest(0.0, 0.6, 1.0, smoothness=3),
            inv.RestToRest(0.0, -0.5, 1.0, smoothness=3)]  # fmt: skip
    with pytest.raises(NumericalError, match=r"did not converge"):
        inv.nonlinear_stable_inversion(chain, Cy, fast, dt=2e-3, accuracy=1e-6, tol=1e-6)
