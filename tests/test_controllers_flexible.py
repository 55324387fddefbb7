"""Tip control of the single flexible link (3 assumed modes): control spillover of rigid
computed torque, tip-deflection feedback, input shaping at the nominal frequency, and
observation spillover of a rigid-model observer.

The link: `fa.FlexibleLink(length=1 m, linear_density=1 kg/m, flexural_rigidity=10 N m^2,
hub_inertia=0.1 kg m^2, tip_mass=0.1 kg, modes=3, damping_ratio=0.005)` in a horizontal plane;
clamped frequencies 9.39, 61.2, 175.6 rad/s. The tip deflection angle `d = w(L) / L` is the
`tip_angle` output minus the joint angle. Residual vibration = RMS of `d` over t in [2, 3] s.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

import flexarm as fa

C = fa.controllers
R = fa.references

KP, KD = 400.0, 40.0  # computed-torque gains (1/s^2, 1/s)


@pytest.fixture(scope="module")
def link() -> fa.FlexibleLink:
    return fa.FlexibleLink(
        length=1.0,
        linear_density=1.0,
        flexural_rigidity=10.0,
        hub_inertia=0.1,
        tip_mass=0.1,
        modes=3,
        damping_ratio=0.005,
    )


def _deflection(link, x: np.ndarray) -> np.ndarray:
    z = np.zeros(link.nx)
    cd = link.output_jacobian(z, "tip_angle")[0] - link.output_jacobian(z, "joint")[0]
    return x @ cd


def _residual(link, res, window=(2.0, 3.0)) -> float:
    d = _deflection(link, res.x[0])
    m = (res.t >= window[0]) & (res.t < window[1])
    return float(np.sqrt(np.mean(d[m] ** 2)))


def _run(link, ctrl, seconds=3.0, dt=2e-4):
    res = fa.rollout(
        link, ctrl, np.zeros(link.nx), dt=dt, steps=round(seconds / dt), record_every=5
    )
    assert res.status[0] == "ok"
    return res


def _ct_nominal_mode(link) -> tuple[float, float]:
    """Frequency (rad/s) and damping ratio of the first flexible mode under computed torque,
    from the closed-loop linearization at rest (`u = M11 (Kp e - Kd theta')`; the bias has no
    gradient at rest in a horizontal plane)."""
    a, b = link.linearization(np.zeros(link.nx))
    k = np.zeros((1, link.nx))
    m11 = link.mass_matrix(np.zeros(link.nq))[0, 0]
    k[0, 0], k[0, link.nq] = m11 * KP, m11 * KD
    ev = np.linalg.eigvals(a - b @ k)
    osc = ev[ev.imag > 1e-6]
    first = osc[np.argmin(np.abs(osc))]
    return float(abs(first)), float(-first.real / abs(first))


def _ct_nominal_mode_fd(link, h: float = 1e-6) -> tuple[float, float]:
    """`_ct_nominal_mode` with `A`, `B` by central differences of `forward_dynamics` (a
    second route to the linearization)."""
    nx = link.nx
    z, u0 = np.zeros(nx), np.zeros(1)
    a = np.column_stack(
        [(link.forward_dynamics(z + h * e, u0) - link.forward_dynamics(z - h * e, u0)) / (2 * h)
         for e in np.eye(nx)]
    )  # fmt: skip
    b = (link.forward_dynamics(z, u0 + h) - link.forward_dynamics(z, u0 - h))[:, None] / (2 * h)
    k = np.zeros((1, nx))
    m11 = link.mass_matrix(np.zeros(link.nq))[0, 0]
    k[0, 0], k[0, link.nq] = m11 * KP, m11 * KD
    ev = np.linalg.eigvals(a - b @ k)
    osc = ev[ev.imag > 1e-6]
    first = osc[np.argmin(np.abs(osc))]
    return float(abs(first)), float(-first.real / abs(first))


def test_rigid_computed_torque_leaves_tip_vibration_and_strain_feedback_damps_it(link):
    """Computed torque designed on the rigid model (modal coordinates set to zero) tracks a
    1 rad quintic move in 1 s at the joint (error < 0.02 rad after it) but leaves the tip
    vibrating: residual deflection RMS > 0.02 rad (measured 0.050 rad, i.e. 5 cm at the tip)
    - the modes it excites (control spillover) are invisible to it. Joint PD to the same
    target (kp = 50 N m/rad, kd = 8 N m s/rad) with tip-deflection-rate feedback (ksd = 4
    N m s/rad) leaves < 1/20 of that (measured 2.4e-4 rad, 200x less; without the deflection
    feedback the same PD leaves 1.6e-2), and the linearized closed loop's first two modes are
    damped to zeta >= 0.4 (joint PD alone: 0.19)."""
    ct = _run(link, C.ComputedTorque(R.quintic([0.0], [1.0], duration=1.0), KP, KD))
    after = ct.t >= 1.0
    assert np.abs(ct.x[0, after, 0] - 1.0).max() < 0.02
    r_ct = _residual(link, ct)
    assert r_ct > 0.02
    pd = _run(link, C.JointPDStrainFeedback(1.0, 50.0, 8.0))
    pds = C.JointPDStrainFeedback(1.0, 50.0, 8.0, ks=0.0, ksd=4.0)
    r_pds = _residual(link, _run(link, pds))
    print(
        f"residual deflection: CT {r_ct:.2e}, PD {_residual(link, pd):.2e}, PD+strain {r_pds:.2e}"
    )
    assert r_pds < r_ct / 20
    assert r_pds < _residual(link, pd) / 10
    a, b = link.linearization(np.zeros(link.nx))
    ev = np.linalg.eigvals(a - b @ pds.gain(link))
    osc = ev[ev.imag > 1e-6]
    osc = osc[np.argsort(np.abs(osc))][:2]
    assert (-osc.real / np.abs(osc) >= 0.4).all()


def test_zv_shaped_reference_cuts_tip_vibration_at_the_nominal_frequency(link):
    """The same computed-torque move, its reference convolved with a ZV shaper designed at the
    nominal first mode of the closed loop (linearized: 8.94 rad/s, zeta = 0.047): residual
    tip vibration cut >= 10x (measured 61x; not more because the arm's motion shifts the mode
    and the second mode is left unshaped). ZVD cuts more (measured 146x)."""
    wn, zeta = _ct_nominal_mode(link)
    # 8.94 rad/s and 0.047 are a regression pin (this function's output when the test was
    # written, 2 and 2 significant digits, tolerance one unit of the last digit). The
    # quantity itself is checked independently here: the same closed loop from a
    # central-difference linearization of `forward_dynamics` (step 1e-6: truncation ~1e-12,
    # rounding ~1e-10 relative on the entries) gives the same mode to 1e-6, so the pin guards
    # the engine's exact (dual-number) linearization, not just itself.
    fd_wn, fd_zeta = _ct_nominal_mode_fd(link)
    assert wn == pytest.approx(fd_wn, rel=1e-6) and zeta == pytest.approx(fd_zeta, rel=1e-6)
    assert wn == pytest.approx(8.94, abs=0.01) and zeta == pytest.approx(0.047, abs=1e-3)
    base = R.quintic([0.0], [1.0], duration=1.0)
    raw = _residual(link, _run(link, C.ComputedTorque(base, KP, KD)))
    zv = _residual(link, _run(link, C.ComputedTorque(base.shaped(C.ZVShaper(wn, zeta)), KP, KD)))
    zvd = _residual(link, _run(link, C.ComputedTorque(base.shaped(C.ZVDShaper(wn, zeta)), KP, KD)))
    print(
        f"residual: raw {raw:.2e}, ZV {zv:.2e} ({raw / zv:.0f}x), ZVD {zvd:.2e} ({raw / zvd:.0f}x)"
    )
    assert raw / zv >= 10
    assert zvd < zv


def _observers(link, rigid_poles=(-20.0, -22.0)):
    """A rigid-model observer (`theta'' = u / M11`, 2 states, poles `rigid_poles` /s) and a
    3-mode observer (the exact 8-state linearization, steady-state Kalman gain), both reading
    the tip angle, both feeding back the same rigid gain (rigid closed-loop poles -4 +- 3i /s)
    on the rigid part of their estimate."""
    z = np.zeros(link.nx)
    j = link.mass_matrix(np.zeros(link.nq))[0, 0]
    rigid = control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0 / j]], [[1.0, 0.0]], [[0.0]])
    k_r = np.asarray(control.place(rigid.A, rigid.B, [-4 + 3j, -4 - 3j]))
    c_tip = link.output_jacobian(z, "tip_angle")
    obs_rigid = C.LuenbergerObserver.from_statespace(
        rigid, link, k_r, poles=list(rigid_poles), period=1e-3, x_op=z, outputs=["tip_angle"]
    )
    full = fa.linearize(link, z, outputs=["tip_angle"])
    k_f = np.zeros((1, link.nx))
    k_f[0, 0], k_f[0, link.nq] = k_r[0, 0], k_r[0, 1]
    obs_full = C.LuenbergerObserver.from_statespace(
        full, link, k_f, QN=np.eye(link.nx), RN=1e-4 * np.eye(1), period=1e-3, x_op=z
    )
    return obs_rigid, obs_full, c_tip


def _closed_loop(link, obs, c_meas):
    """Eigenvalues of plant + observer-based feedback, linearized at rest (continuous time)."""
    a, b = link.linearization(np.zeros(link.nx))
    top = np.hstack([a, -b @ obs.K])
    bot = np.hstack([obs.L @ c_meas, obs.A - obs.B @ obs.K - obs.L @ obs.C])
    return np.linalg.eigvals(np.vstack([top, bot]))


def _closed_loop_by_control(link, obs):
    """Closed-loop poles of the plant and `u = -K xhat`, `xhat' = (A - B K - L C) xhat + L y`
    (the observer's own matrices) by `control.feedback` (positive feedback of `y -> u`)."""
    plant = fa.linearize(link, np.zeros(link.nx), outputs=["tip_angle"])
    plant = control.ss(plant.A, plant.B, plant.C, plant.D)
    ctrl = control.ss(obs.A - obs.B @ obs.K - obs.L @ obs.C, obs.L, -obs.K, 0.0)
    return control.poles(control.feedback(plant, ctrl, sign=1))


def test_rigid_observer_shows_observation_spillover_three_mode_observer_does_not(link):
    """The tip angle is `theta + d`: the rigid-model observer reads the modal deflection `d` as
    rigid motion (observation spillover, `C_e x_e` in Balas's terms) and feeds it back through
    the torque, which drives the modes (control spillover). Linear analysis at rest: the loop
    is stable only with a slow observer and goes unstable as its bandwidth grows (max Re of the
    closed loop: -0.25, +1.70, +3.56 /s for observer poles at -10, -20, -40 /s; the unstable
    pair near 17 rad/s is the first mode, pulled by the feedback). The 3-mode observer, whose
    model contains `d`, with the same rigid feedback gain: stable (max Re = -1.0 /s).
    Simulation (RK4, 1 ms, from 0.1 rad at rest, 10 s; the observers run in discrete time):
    with the -20 /s rigid observer the deflection grows past 1 rad (or the rollout diverges);
    with the 3-mode observer everything settles (|x| < 1e-4)."""
    re_max = []
    for poles in ((-10.0, -12.0), (-20.0, -22.0), (-40.0, -44.0)):
        obs_rigid, obs_full, c_tip = _observers(link, poles)
        re_max.append(_closed_loop(link, obs_rigid, c_tip).real.max())
        # Second route to the same loop: python-control's interconnection of the plant
        # (linearized, tip-angle output) and the observer-based controller y -> u.
        assert _closed_loop_by_control(link, obs_rigid).real.max() == pytest.approx(
            re_max[-1], abs=1e-8
        )
    # [-0.25, 1.70, 3.56] is a regression pin (these eigenvalues when the test was written,
    # to 0.01 /s). What the test argues, stable for the slow observer and unstable for the
    # faster ones, is checked independently by the interconnection above and, in the
    # nonlinear system, by the rollouts below.
    np.testing.assert_allclose(re_max, [-0.25, 1.70, 3.56], atol=0.01)
    obs_rigid, obs_full, c_tip = _observers(link)
    assert _closed_loop(link, obs_full, c_tip).real.max() < -0.5
    x0 = np.zeros(link.nx)
    x0[0] = 0.1
    kw = {"dt": 1e-3, "steps": 10_000, "record_every": 10}
    res_r = fa.rollout(link, obs_rigid, x0, **kw)
    d = np.abs(_deflection(link, res_r.x[0]))
    print(f"rigid observer: status {res_r.status[0]}, max |d| = {np.nanmax(d):.3g} rad")
    assert res_r.status[0] != "ok" or np.nanmax(d) > 1.0
    res_f = fa.rollout(link, obs_full, x0, **kw)
    assert res_f.status[0] == "ok"
    print(f"3-mode observer: final max |x| = {np.abs(res_f.x_final[0]).max():.2e}")
    assert np.abs(res_f.x_final[0]).max() < 1e-4
