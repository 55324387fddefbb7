"""`PID` (native, `flexcore::control::pid`) against closed forms on a rigid link without
gravity, `J theta'' = u`: the PD loop is `J s^2 + kd s + kp`, the PID loop with a constant
input disturbance `d` has no steady error, and the PD loop settles at `d / kp`."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm.controllers import PID, Disturbed, Step

# A rigid rod pivoted at one end, in the horizontal plane: J = Jh + m l^2 / 12 + m (l/2)^2.
M, L, JH = 2.0, 0.5, 0.05
J = JH + M * L**2 / 3.0
LINK = fa.PlanarChain([fa.Link.rigid(M, L, joint_inertia=JH)], gravity=(0.0, 0.0))
DT = 1e-3


def second_order_step(t, r, kp, kd):
    """theta(t) of `J theta'' + kd theta' + kp theta = kp r` from rest (underdamped)."""
    sigma = kd / (2 * J)
    omega = np.sqrt(kp / J - sigma**2)
    return r * (1 - np.exp(-sigma * t) * (np.cos(omega * t) + sigma / omega * np.sin(omega * t)))


def test_pd_part_follows_the_closed_loop_characteristic_polynomial():
    assert LINK.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(J, rel=1e-12)
    kp, kd, r = 20.0, 1.0, 0.3
    ctrl = PID.on_joints(LINK, r, kp=kp, kd=kd)
    res = fa.rollout(LINK, ctrl, np.zeros(2), dt=DT, steps=3000)
    # Exact on the control grid: with the input held over each step the plant is the ZOH
    # double integrator (RK4 integrates its piecewise-quadratic angle exactly), so the loop is
    # x_{k+1} = (Ad - Bd K) x_k + Bd kp r with K = [kp, kd].
    Ad = np.array([[1.0, DT], [0.0, 1.0]])
    Bd = np.array([DT**2 / (2 * J), DT / J])
    Acl = Ad - np.outer(Bd, [kp, kd])
    x, grid = np.zeros(2), [0.0]
    for _ in range(3000):
        x = Acl @ x + Bd * kp * r
        grid.append(x[0])
    assert np.max(np.abs(res.x[0, :, 0] - np.array(grid))) < 1e-12
    # Its poles are those of the characteristic polynomial J s^2 + kd s + kp, mapped by
    # z = exp(s dt), up to the hold's half-step delay: O(|s| dt) relative (measured 2.5e-3,
    # about |s| dt / 4 with |s| = 9.6 rad/s).
    s_cont = np.sort_complex(np.roots([J, kd, kp]))
    s_disc = np.sort_complex(np.log(np.linalg.eigvals(Acl)) / DT)
    assert np.max(np.abs(s_disc - s_cont) / np.abs(s_cont)) < 0.5 * np.abs(s_cont[0]) * DT
    # And the continuous closed form, which the zero-order hold lags by dt/2: on this lightly
    # damped loop (zeta = 0.24) measured 4.3e-3 of the step.
    exact = second_order_step(res.t, r, kp, kd)
    assert np.max(np.abs(res.x[0, :, 0] - exact)) < 6e-3 * r
    # Derivative from the filtered difference instead of the measured rate: close to it for
    # a filter much faster than the loop (tf = 2 ms against omega ~ 7 rad/s).
    filtered = PID(np.array([[1.0, 0.0]]), r, kp=kp, kd=kd, tf=2e-3)
    res_f = fa.rollout(LINK, filtered, np.zeros(2), dt=DT, steps=3000)
    assert np.max(np.abs(res_f.x[0, :, 0] - exact)) < 2e-2 * r


def test_integral_action_rejects_a_constant_disturbance():
    d, kp, ki, kd = 0.2, 20.0, 10.0, 4.0
    steps = 20000
    pd = Disturbed(PID.on_joints(LINK, 0.0, kp=kp, kd=kd), [Step(0.0, d)])
    pid = Disturbed(PID.on_joints(LINK, 0.0, kp=kp, ki=ki, kd=kd), [Step(0.0, d)])
    res_pd = fa.rollout(LINK, pd, np.zeros(2), dt=DT, steps=steps)
    res_pid = fa.rollout(LINK, pid, np.zeros(2), dt=DT, steps=steps)
    # Without the integrator the error settles at the DC gain d / kp; with it, at zero.
    assert res_pd.x_final[0, 0] == pytest.approx(d / kp, rel=1e-6)
    assert abs(res_pid.x_final[0, 0]) < 1e-6 * d


def test_anti_windup_shortens_the_overshoot_after_saturation():
    r, kp, ki, kd, u_max = 1.0, 20.0, 20.0, 3.0, 1.0
    runs = {}
    for mode in ("clamp", "none"):
        ctrl = PID.on_joints(LINK, r, kp=kp, ki=ki, kd=kd, u_max=u_max, anti_windup=mode)
        runs[mode] = fa.rollout(LINK, ctrl, np.zeros(2), dt=DT, steps=8000)
    over = {m: float(np.max(res.x[0, :, 0]) - r) for m, res in runs.items()}
    assert np.max(np.abs(runs["clamp"].u)) <= u_max
    # The wound-up integrator overshoots far more and is still ringing at 8 s; with
    # conditional integration the loop has settled.
    assert over["none"] > 2 * max(over["clamp"], 0.01), over
    assert abs(runs["clamp"].x_final[0, 0] - r) < 1e-3
    assert abs(runs["none"].x_final[0, 0] - r) > 10 * abs(runs["clamp"].x_final[0, 0] - r)


def test_bad_pid_parameters_name_the_field():
    C = np.array([[1.0, 0.0]])
    with pytest.raises(ValueError, match=r"kp\[0\] = -1 is invalid: expected a finite number >= 0"):
        PID(C, 0.0, kp=-1.0)
    with pytest.raises(ValueError, match="anti_windup"):
        PID(C, 0.0, anti_windup="backcalc")
    with pytest.raises(ValueError, match=r"pid\.C = shape \(1, 3\) is invalid"):
        PID(np.zeros((1, 3)), 0.0).build(LINK)
    with pytest.raises(ValueError, match="C_rate"):
        PID(C, 0.0, C_rate=np.zeros((2, 2))).build(LINK)
