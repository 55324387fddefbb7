"""Tip tracking on the nonlinear flexible link (issue 16): stable inversion + LQR against rigid
computed torque, output redefinition and the causal exact inverse; input-output
linearization and its zero dynamics.

The link is docs/design.md's example (three clamped-mass modes, 1 % damping, horizontal), the
move a 0.5 rad rest-to-rest quintic of the tip in 1 s, torque limit 3 N m for every law.
"""

from __future__ import annotations

import numpy as np
import pytest
from tip_support import link

import flexarm as fa
from flexarm import analysis
from flexarm import controllers as C
from flexarm.inversion import RestToRest
from flexarm.inversion.comparison import compare_tip_tracking

MOVE = RestToRest(0.0, 0.5, 1.0, smoothness=2)


@pytest.fixture(scope="module")
def runs():
    return compare_tip_tracking(link(3, 0.01), MOVE, u_max=3.0)


def test_stable_inversion_beats_rigid_computed_torque_by_100x(runs) -> None:
    runs, inv = runs
    stable, rigid = runs["stable"], runs["rigid"]
    assert stable.status == rigid.status == "ok"
    # Measured: 8.9e-5 rad against 4.2e-2 rad (x470). The residual error of (d) is the
    # zero-order hold of u_ff over 1 ms and the nonlinearity the linear inverse ignores.
    assert stable.rms * 100 <= rigid.rms, (stable.rms, rigid.rms)
    # Bounded internal state: the deflections stay those of the planned motion (2 cm).
    assert np.max(stable.deflection) < 0.03
    planned = np.max(np.abs(inv.x[:, 1:4]))
    assert np.max(stable.deflection) == pytest.approx(planned, rel=0.05)
    # The pre-actuation is visible: the hub moves before the tip trajectory starts.
    before = stable.t < 0
    assert np.max(np.abs(stable.u[before])) > 0.1
    # Output redefinition is causal and bounded but tracks a point, not the tip.
    assert runs["redefined"].status == "ok"
    assert stable.rms * 10 < runs["redefined"].rms < rigid.rms


def test_causal_exact_inversion_of_the_tip_diverges() -> None:
    # Input-output linearization of the tip angle imposes y'' = v exactly; its zero dynamics
    # (tip zeros +37.3 / -33.5 rad/s and the fast pairs) grow until the state bound.
    model = link(3, 0.01)
    ref = fa.references.quintic([0.0], [0.5], 1.0)
    law = C.OutputLinearization.from_natural_frequency("tip_angle", ref, 20.0, 1.0)
    res = fa.rollout(model, law, np.zeros(model.nx), dt=1e-3, steps=1500, state_bound=1e3,
                     outputs=["tip_angle"])  # fmt: skip
    assert res.status[0] in ("diverged", "non_finite"), res.status
    k = res.fail_step[0]
    assert 0 < k < 1500  # measured: fails at t = 0.16 s
    # Until it blows up the tip does follow the reference: exact (causal) inversion.
    early = res.t < 0.5 * k * 1e-3
    q, _, _ = ref.eval(res.t[early])
    assert np.max(np.abs(res.y[0, early, 0] - q[:, 0])) < 1e-4


def test_reflected_tip_linearization_follows_the_zero_dynamics() -> None:
    # y = reflected tip held at 0 from a deflected start with y = y' = 0: the rest of the
    # state moves on the zero dynamics, which analysis.zero_dynamics integrates (DOP853,
    # rtol 1e-10) from the Python model functions: an independent second implementation.
    model = link(2, 0.01)
    zd = analysis.zero_dynamics(model, np.zeros(model.nx), "reflected_tip")
    eta0 = np.array([0.01, -0.005])[: zd.n_eta]
    q0 = zd.q_of(eta0)
    x0 = np.concatenate([q0, np.zeros(model.nq)])
    # A stiff outer loop (200 rad/s) holds y against the zero-order hold of u.
    law = C.OutputLinearization("reflected_tip", fa.references.setpoint([0.0]), 4e4, 400.0)
    res = fa.rollout(model, law, x0, dt=1e-4, steps=5000, record_every=10,
                     outputs=["reflected_tip"])  # fmt: skip
    assert res.status[0] == "ok"
    assert np.max(np.abs(res.y[0, :, 0])) < 1e-5  # measured 1.4e-6 (0.01 of the state)
    sim = zd.simulate(eta0, np.zeros(zd.n_eta), (0.0, res.t[-1]), t_eval=res.t)
    eta = np.array([zd.eta_of(x[: model.nq]) for x in res.x[0]])
    # The held input leaves y'' = v only at the samples: the rollout leaves the manifold by
    # O(dt^2..dt^3) (measured 1.0e-4 of |eta0| at dt = 0.1 ms, 1.4e-5 at 0.05 ms).
    np.testing.assert_allclose(eta, sim.eta, atol=3e-4 * np.max(np.abs(eta0)))
    # Minimum phase with 1 % damping: the zero dynamics (-0.045 +- 6.47j, -0.65 +- 63.2j
    # rad/s) are stable, and the rollout stays bounded (the modes exchange energy).
    assert zd.verdict() == "minimum-phase"
    assert np.max(np.abs(eta)) < 2 * np.max(np.abs(eta0))  # measured 1.11


def test_output_linearization_rejects_a_nonlinear_output() -> None:
    model = link(2)
    law = C.OutputLinearization("tip_position", fa.references.setpoint([0.0]), 1.0, 1.0)
    with pytest.raises(fa.ParameterError, match=r"'tip_position' is not linear in q"):
        fa.rollout(model, law, np.zeros(model.nx), dt=1e-3, steps=2)


def test_time_varying_gain_and_the_trajectory_ends() -> None:
    # A time-varying gain (n, nu, nx) equal to the constant one gives the same rollout (up to
    # the rounding of the interpolation (1 - w) K + w K); before its first sample and after
    # its last the trajectory is held.
    model = link(2, 0.01)
    n = 50
    x_d = np.zeros((n, model.nx))
    x_d[:, 0] = np.linspace(0.0, 0.2, n)
    u_ff = np.linspace(0.0, 0.1, n)
    K = np.ones((1, model.nx))
    const = C.TrajectoryTracking(-0.01, 1e-3, x_d, u_ff, K)
    varying = C.TrajectoryTracking(-0.01, 1e-3, x_d, u_ff, np.repeat(K[None], n, axis=0))
    a = fa.rollout(model, const, np.zeros(model.nx), dt=1e-3, steps=80)
    b = fa.rollout(model, varying, np.zeros(model.nx), dt=1e-3, steps=80)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-14)
    # At rollout step 0 the sample s = -0.01 s (index 0): u = u_ff[0] - K (x0 - x_d[0]).
    assert a.u[0, 0, 0] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(
        ValueError,
        match=r"K = shape \(3, 1, 6\) is invalid: expected shape \(1, 6\) or \(50, 1, 6\)",
    ):
        bad = C.TrajectoryTracking(0.0, 1e-3, x_d, u_ff, np.ones((3, 1, model.nx)))
        fa.rollout(model, bad, np.zeros(model.nx), dt=1e-3, steps=2)
