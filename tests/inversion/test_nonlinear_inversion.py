"""Nonlinear stable inversion of the flexible link's tip (issue 16).

Independent truth: the native nonlinear model simulated open loop (RK4 at 0.1 ms) with the
computed input must reproduce the tip trajectory; the linear inverse on the same fast move
misses it by 0.1 rad, which is the nonlinearity the Newton iteration removes.
"""

from __future__ import annotations

import numpy as np
import pytest
from tip_support import link

import flexarm as fa
from flexarm import controllers as C
from flexarm import inversion as inv
from flexarm.errors import ParameterError

# A fast, large move (1.5 rad in 0.6 s) so that the inertia's dependence on the deflection
# and the Coriolis terms matter; one mode keeps the collocation small.
MOVE = inv.RestToRest(0.0, 1.5, 0.6, smoothness=3)


def _open_loop_tip_error(model, t, u, x0) -> float:
    dt = 1e-4
    tf = np.arange(t[0], t[-1], dt)
    uf = np.interp(tf + dt / 2, t, u)  # the held value at mid-interval
    res = fa.rollout(model, C.OpenLoop(uf), x0, dt=dt, steps=tf.size, outputs=["tip_angle"])
    tt = res.t + t[0]
    during = tt <= MOVE.end
    return float(np.max(np.abs(res.y[0, during, 0] - MOVE(tt[during]))))


def test_newton_from_the_linear_inverse_converges_and_tracks_the_nonlinear_tip() -> None:
    # The linear link (as before stiffening became the default): the test measures how far
    # its nonlinear terms move the inverse.
    model = link(1, 0.01).replace(centrifugal_stiffening=False)
    nl = inv.nonlinear_stable_inversion(model, "tip_angle", MOVE, dt=2e-3, accuracy=1e-6,
                                        tol=1e-6)  # fmt: skip
    assert nl.converged and nl.iterations <= 10  # measured 5 iterations, 658 nodes
    assert nl.residual <= 1e-6
    # The nonlinear correction is large here (1.3 N m of 9.3 N m).
    assert nl.correction > 0.1 * np.max(np.abs(nl.u))
    # Bounded, starting and ending at rest.
    assert np.max(np.abs(nl.x[0])) < 1e-5 and np.max(np.abs(nl.x[-1, 1:])) < 1e-5
    e_nl = _open_loop_tip_error(model, nl.t, nl.u[:, 0], nl.x[0])
    e_lin = _open_loop_tip_error(model, nl.linear.t, nl.linear.u, nl.linear.x[0])
    # Measured 1.4e-5 rad (linear interpolation of u on the 2 ms grid) against 0.10 rad.
    assert e_nl < 1e-4, e_nl
    assert e_lin > 100 * e_nl, (e_lin, e_nl)


def test_nonlinear_inversion_rejects_a_rough_trajectory() -> None:
    with pytest.raises(ParameterError, match=r"not smooth enough: its acceleration jumps"):
        inv.nonlinear_stable_inversion(
            link(1), "tip_angle", inv.RestToRest(0.0, 1.0, 1.0, smoothness=1), dt=1e-2
        )
