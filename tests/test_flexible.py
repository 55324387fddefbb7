"""Flexible-link models from Python: frequencies against the exact hub-pinned beam, the general
chain against the closed forms, per-rollout parameter sets, determinism, and the stiff
integrator. Every tolerance is stated with where it comes from."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

import flexarm as fa

# The link of docs/design.md's first-cut example: L = 1 m, rho = 1 kg/m, EI = 10 N m^2.
L, RHO, EI, J_HUB, M_TIP = 1.0, 1.0, 10.0, 0.1, 0.1


def hub_pinned_roots(n: int, mu_h: float, mu: float, mu_j: float = 0.0) -> np.ndarray:
    """First `n` roots beta > 0 of the hub-pinned Euler-Bernoulli link, solved here from the
    classical cos/sin/cosh/sinh form (independent of the Rust bounded basis):
    U = A cos + B sin + C cosh + D sinh in beta*xi, with U(0) = 0, U''(0) + mu_h b^3 U'(0) = 0
    (hub balance J_h theta_tt = EI u_xx(0)), U''(1) - mu_j b^3 U'(1) = 0 and
    U'''(1) + mu b U(1) = 0 (tip payload). Rows are divided by cosh(beta) where it multiplies,
    so the determinant stays O(1) up to beta ~ 30."""

    def det(b: float) -> float:
        c, s, ch, sh = np.cos(b), np.sin(b), np.cosh(b), np.sinh(b)
        kh, kj, m = mu_h * b**3, mu_j * b**3, mu * b
        rows = np.array(
            [
                [1.0, 0.0, 1.0, 0.0],
                [-1.0, kh, 1.0, kh],
                [-c + kj * s, -s - kj * c, ch - kj * sh, sh - kj * ch],
                [s + m * c, -c + m * s, sh + m * ch, ch + m * sh],
            ]
        )
        rows[2:] /= ch
        return float(np.linalg.det(rows))

    grid = np.linspace(0.3, 40.0, 40_000)
    values = np.array([det(b) for b in grid])
    roots = []
    for a, b, fa_, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if fa_ * fb < 0:
            roots.append(brentq(det, a, b, xtol=1e-14, rtol=1e-15))
            if len(roots) == n:
                break
    return np.array(roots)


def test_linearized_frequencies_match_the_hub_pinned_beam() -> None:
    # Rayleigh-Ritz with 5 clamped-free modes: eigenvalues of A at rest (zero gravity) converge
    # from above to the exact hub-pinned frequencies. Bounds asked for: mode 1 within 0.1 %,
    # mode 2 within 1 %. Measured 2.8e-5 and 3.3e-4.
    link = fa.FlexibleLink(
        length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=J_HUB, tip_mass=M_TIP,
        modes=5, boundary="clamped_free", gravity=0.0,
    )  # fmt: skip
    a, _ = link.linearization(np.zeros(link.nx))
    ev = np.linalg.eigvals(a)
    w_model = np.sort(ev.imag[ev.imag > 1e-6])
    assert w_model.shape == (5,)
    # The rigid-body mode is a double zero eigenvalue.
    assert np.sum(np.abs(ev) < 1e-6) == 2
    beta = hub_pinned_roots(2, J_HUB / (RHO * L**3), M_TIP / (RHO * L))
    w_exact = (beta / L) ** 2 * np.sqrt(EI / RHO)
    errors = w_model[:2] / w_exact - 1.0
    print("hub-pinned omega exact", w_exact, "model", w_model[:2], "rel. error", errors)
    assert np.all(errors > -1e-12), "Rayleigh-Ritz bounds the frequencies from above"
    assert errors[0] < 1e-3
    assert errors[1] < 1e-2
    # The same from the convenience method.
    np.testing.assert_allclose(link.natural_frequencies(), w_model, rtol=1e-12)


def test_clamped_mass_modes_converge_faster() -> None:
    # With the payload in the shape functions, three modes already give mode 1 to 1e-4 and
    # mode 2 to 1e-3 (measured 4.4e-6 and 6.9e-6).
    link = fa.FlexibleLink(length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=J_HUB,
                           tip_mass=M_TIP, modes=3, boundary="clamped_mass")  # fmt: skip
    beta = hub_pinned_roots(2, J_HUB / (RHO * L**3), M_TIP / (RHO * L))
    w_exact = (beta / L) ** 2 * np.sqrt(EI / RHO)
    errors = link.natural_frequencies()[:2] / w_exact - 1.0
    print("clamped-mass, 3 modes: rel. errors", errors)
    assert 0 <= errors[0] < 1e-4 and 0 <= errors[1] < 1e-3


def _smooth_torque(steps: int, dt: float, amplitude: float = 0.5) -> np.ndarray:
    t = np.arange(steps) * dt
    return (amplitude * np.sin(2 * np.pi * 0.5 * t) * (1 - np.exp(-t / 0.2)))[None, :, None]


def test_one_link_chain_equals_the_closed_form_link() -> None:
    # Same physics by two formulations (closed form vs. the general chain's Kane-form sums):
    # they differ only by rounding, which a 5 s RK4 rollout of this damped, regular motion keeps
    # below 1e-12 (measured 7e-16).
    g = 9.81
    link = fa.FlexibleLink(length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=J_HUB,
                           tip_mass=M_TIP, tip_inertia=0.002, modes=3, damping_ratio=0.01,
                           gravity=g, hub_friction=0.05,
                           # The chain's flexible links have no centrifugal stiffening.
                           centrifugal_stiffening=False)  # fmt: skip
    chain = fa.PlanarChain(
        [fa.Link.flexible(L, RHO, EI, modes=3, boundary="clamped_mass", damping_ratio=0.01,
                          joint_inertia=J_HUB, tip_mass=M_TIP, tip_inertia=0.002,
                          joint_friction=0.05)],
        gravity=(0.0, -g),
    )  # fmt: skip
    assert chain.nx == link.nx
    dt, steps = 1e-3, 5000
    x0 = np.zeros(link.nx)
    x0[0] = 0.3
    ctrl = fa.controllers.OpenLoop(_smooth_torque(steps, dt))
    a = fa.rollout(link, ctrl, x0, dt=dt, steps=steps)
    b = fa.rollout(chain, ctrl, x0, dt=dt, steps=steps)
    assert a.status[0] == "ok" and b.status[0] == "ok"
    err = np.abs(a.x - b.x).max()
    print("one-link chain vs closed form, max |dx| over 5 s:", err)
    assert err < 1e-12


def test_rigid_two_link_chain_equals_two_link_arm() -> None:
    # The Acrobot with the seed's link geometry (but distributed inertia and friction), from a
    # moderate swing; both closed form and chain are integrated by RK4 at 1 ms for 5 s. The
    # motion is a regular swing (largest Lyapunov growth small over 5 s), so rounding-level
    # differences stay below 1e-12 (measured 3e-15).
    p = dict(m1=1.0, m2=1.5, l1=1.0, l2=1.2, lc1=0.45, lc2=0.6, I1=0.09, I2=0.2, b1=0.1, b2=0.05)
    arm = fa.TwoLinkArm(**p, actuated=(False, True))
    chain = fa.PlanarChain(
        [fa.Link.rigid(p["m1"], p["l1"], p["lc1"], p["I1"], joint_friction=p["b1"]),
         fa.Link.rigid(p["m2"], p["l2"], p["lc2"], p["I2"], joint_friction=p["b2"])],
        actuated=[False, True],
    )  # fmt: skip
    dt, steps = 1e-3, 5000
    x0 = np.array([0.4, -0.3, 0.0, 0.2])
    ctrl = fa.controllers.OpenLoop(_smooth_torque(steps, dt, 1.0))
    a = fa.rollout(arm, ctrl, x0, dt=dt, steps=steps)
    b = fa.rollout(chain, ctrl, x0, dt=dt, steps=steps)
    err = np.abs(a.x - b.x).max()
    print("rigid two-link chain vs TwoLinkArm, max |dx| over 5 s:", err)
    assert err < 1e-12


@pytest.mark.parametrize("integrator", ["rk4", "rosenbrock"])
def test_per_rollout_payloads_equal_single_runs_bit_for_bit(integrator: str) -> None:
    base = fa.FlexibleLink(length=L, linear_density=RHO, flexural_rigidity=EI,
                           hub_inertia=J_HUB, tip_mass=M_TIP, modes=3)  # fmt: skip
    masses = np.linspace(0.0, 0.5, 8)
    models = [base.replace(tip_mass=float(m)) for m in masses]
    dt, steps = 2e-3, 500
    x0 = np.zeros((len(models), base.nx))
    x0[:, 0] = np.linspace(-0.2, 0.2, len(models))
    ctrl = fa.controllers.OpenLoop(_smooth_torque(steps, dt))
    batch = fa.rollout(models, ctrl, x0, dt=dt, steps=steps, integrator=integrator)
    for i, m in enumerate(models):
        one = fa.rollout(m, ctrl, x0[i], dt=dt, steps=steps, integrator=integrator)
        assert np.array_equal(one.x[0], batch.x[i])
    # The payload matters: the runs differ.
    assert np.abs(batch.x[0] - batch.x[-1]).max() > 1e-3


def test_chain_batches_are_identical_for_any_thread_count() -> None:
    chain = fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 20.0, modes=2),
                            fa.Link.flexible(0.8, 0.8, 10.0, modes=2, tip_mass=0.1)],
                           gravity=(0.0, -9.81))  # fmt: skip
    models = [chain.replace_link(-1, tip_mass=float(m)) for m in np.linspace(0, 0.3, 33)]
    x0 = np.zeros((33, chain.nx))
    x0[:, 0] = np.linspace(0, 1.0, 33)
    ctrl = fa.controllers.ZeroInput()
    runs = [fa.rollout(models, ctrl, x0, dt=1e-3, steps=300, threads=t) for t in (1, 2, None)]
    for r in runs[1:]:
        assert np.array_equal(r.x, runs[0].x)
        assert (r.status == "ok").all()


# The stiff case: 6 clamped-free modes of a stiffer link (EI = 50 N m^2): first mode ~45 rad/s,
# highest ~2000 rad/s, so at dt = 2 ms |lambda| dt ~ 4 > 2.78, beyond RK4's stability limit.
STIFF = dict(length=1.0, linear_density=1.0, flexural_rigidity=50.0, hub_inertia=0.1,
             tip_mass=0.1, modes=6, boundary="clamped_free", damping_ratio=0.005)  # fmt: skip


@pytest.mark.parametrize("input_kind", ["smooth", "step"])
def test_rk4_diverges_and_rosenbrock_is_stable_and_accurate_at_2ms(input_kind: str) -> None:
    # The linear model: with centrifugal stiffening the diverging RK4 run makes the mass
    # matrix indefinite before the state overflows, and is reported as `model_error` instead.
    link = fa.FlexibleLink(**STIFF, centrifugal_stiffening=False)
    w = link.natural_frequencies()
    dt, steps = 2e-3, 1000
    assert w.max() * dt > 2.83  # beyond RK4's imaginary-axis limit 2 sqrt(2)
    x0 = np.zeros(link.nx)
    u = _smooth_torque(steps, dt) if input_kind == "smooth" else np.full((1, steps, 1), 0.5)
    ctrl = fa.controllers.OpenLoop(u)
    rk4 = fa.rollout(link, ctrl, x0, dt=dt, steps=steps, integrator="rk4")
    assert rk4.status[0] in ("diverged", "non_finite")
    ros = fa.rollout(link, ctrl, x0, dt=dt, steps=steps, integrator="rosenbrock")
    assert ros.status[0] == "ok"
    ref = fa.rollout(link, ctrl, x0, dt=dt, steps=steps, integrator="dopri5",
                     rtol=1e-11, atol=1e-12)  # fmt: skip
    # Errors of what a controller sees, over 2 s: hub angle (rad) and tip position (m).
    err_joint = np.abs(ros.x[0, :, 0] - ref.x[0, :, 0]).max()
    tip = np.array([link.output(x, "tip_position") for x in ros.x[0]])
    tip_ref = np.array([link.output(x, "tip_position") for x in ref.x[0]])
    err_tip = np.abs(tip - tip_ref).max()
    swing = np.abs(ref.x[0, :, 0]).max()
    print(
        f"[{input_kind}] RK4 {rk4.status[0]} at step {rk4.fail_step[0]}; rosenbrock vs dopri5: "
        f"hub angle {err_joint:.2e} rad (swing {swing:.2f} rad), tip {err_tip:.2e} m"
    )
    if input_kind == "smooth":
        # A smooth 0.5 Hz torque hardly excites the modes: the error is the method's third-
        # order error on the slow motion (omega dt ~ 0.006 for the forcing, 0.09 for mode 1).
        # Measured 1.6e-8 rad and 6e-9 m; bound 1e-6, five orders below the 0.46 rad swing.
        assert err_joint < 1e-6 and err_tip < 1e-6
    else:
        # A torque step excites every mode. Modes 4-6 (omega dt = 1.6 to 4) are not resolved
        # by any 2 ms step: the L-stable method damps them instead of tracking them, so its
        # error there is their whole amplitude (~1e-7 m modal deflection, ~2e-5 m/s modal
        # velocity), which couples into hub and tip at the 1e-6 level. Measured 1.6e-6 rad
        # and 1.2e-6 m on a 1.9 rad slew; bound 1e-5.
        assert err_joint < 1e-5 and err_tip < 1e-5


def test_rosenbrock_converges_at_third_order_on_the_flexible_link() -> None:
    # With every mode resolved (3 modes, EI = 10: omega_max dt <= 0.36 at dt = 2 ms), halving
    # dt divides the error by ~2^3. Observed order must be within [2.5, 3.5] (pre-asymptotic
    # effects of the stiffest mode). Measured 1.4e-4 and 1.7e-5: order 2.97.
    link = fa.FlexibleLink(length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=J_HUB,
                           tip_mass=M_TIP, modes=3)  # fmt: skip
    t_end = 1.0
    x0 = np.zeros(link.nx)
    x0[0] = 0.5
    x0[1] = 0.01

    def final(integrator: str, dt: float, **kw: float) -> np.ndarray:
        steps = round(t_end / dt)
        r = fa.rollout(link, fa.controllers.ZeroInput(), x0, dt=dt, steps=steps,
                       integrator=integrator, record_every=0, **kw)  # fmt: skip
        return r.x_final[0]

    ref = final("dopri5", 1e-3, rtol=1e-12, atol=1e-13)
    e1 = np.abs(final("rosenbrock", 2e-3) - ref).max()
    e2 = np.abs(final("rosenbrock", 1e-3) - ref).max()
    order = np.log2(e1 / e2)
    print(f"rosenbrock errors {e1:.2e} (2 ms), {e2:.2e} (1 ms): order {order:.2f}")
    assert 2.5 < order < 3.5


def test_python_callback_equals_native_controller_on_a_flexible_chain() -> None:
    # Lockstep (Python callable) and native modes share the stepper, also for the implicit
    # method's Jacobian workspace: same bits.
    chain = fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 20.0, modes=2, damping_ratio=0.01),
                            fa.Link.rigid(0.5, 0.5).passive()])  # fmt: skip
    n, steps, every, dt = 4, 200, 5, 2e-3
    u = np.random.default_rng(3).normal(0, 0.5, (n, steps // every, 1))
    x0 = np.zeros((n, chain.nx))
    x0[:, 0] = np.linspace(0.1, 0.4, n)

    def fn(t: float, x: np.ndarray) -> np.ndarray:
        return u[:, int(round(t / (dt * every)))]

    for integrator in ("rk4", "rosenbrock"):
        kw = dict(dt=dt, steps=steps, control_every=every, integrator=integrator)
        native = fa.rollout(chain, fa.controllers.OpenLoop(u), x0, **kw)
        lock = fa.rollout(chain, fa.controllers.Callback(fn), x0, **kw)
        assert native.ok.all() and native.x.tobytes() == lock.x.tobytes()
