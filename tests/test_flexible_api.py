"""The flexible-model API: bad inputs named, explicit modal arrays (a finite-element link built
in Python), shapes and names, the flexible-joint arm, and hypothesis properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import eigh

import flexarm as fa

BASE = dict(length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1,
            tip_mass=0.1, modes=3)  # fmt: skip


# Bad inputs -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: fa.FlexibleLink(**(BASE | dict(length=-1))), r"^length = -1 is invalid"),
        (lambda: fa.FlexibleLink(**(BASE | dict(flexural_rigidity=0.0))),
         r"^flexural_rigidity = 0 is invalid"),
        (lambda: fa.FlexibleLink(**(BASE | dict(hub_inertia=-0.1))), r"^hub_inertia = -0.1"),
        (lambda: fa.FlexibleLink(**(BASE | dict(tip_mass=float("nan")))), r"^tip_mass = NaN"),
        (lambda: fa.FlexibleLink(**(BASE | dict(modes=41))), r"^modes = 41 is invalid"),
        (lambda: fa.FlexibleLink(**(BASE | dict(modes=-1))), r"^modes = -1 is invalid"),
        (lambda: fa.FlexibleLink(**(BASE | dict(boundary="pinned"))), r"^boundary = \"pinned\""),
        (lambda: fa.FlexibleLink(**(BASE | dict(damping_ratio=-0.1))),
         r"^damping_ratio\[0\] = -0.1"),
        (lambda: fa.FlexibleLink(**(BASE | dict(damping_ratio=[0.1, 0.1]))),
         r"^damping_ratio = length 2 is invalid"),
        (lambda: fa.FlexibleLink(**(BASE | dict(gravity=(float("nan"), -9.81)))),
         r"^gravity\[0\] = NaN is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0), fa.Link.rigid(1.0, -1)]),
         r"^links\[1\]\.length = -1 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(0.0, 1.0)]), r"^links\[0\]\.mass = 0 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0, inertia=-1.0)]),
         r"^links\[0\]\.inertia = -1 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0),
                                 fa.Link.flexible(1.0, 1.0, 0.0)]),
         r"^links\[1\]\.flexural_rigidity = 0 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 1.0, tip_mass=-1.0)]),
         r"^links\[0\]\.tip_mass = -1 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 1.0, joint_inertia=-1.0)]),
         r"^links\[0\]\.joint_inertia = -1 is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0)], gravity=(0.0, float("inf"))),
         r"^gravity\[1\] = inf is invalid"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0)], actuated=[True, False]),
         r"actuated has 2 entries but there are 1 links"),
        (lambda: fa.PlanarChain([]), r"links must be a non-empty list"),
        (lambda: fa.FlexibleJointArm.single_link(1.0, 1.0, motor_inertia=0.1, stiffness=-5.0),
         r"^joints\[0\]\.stiffness = -5 is invalid"),
        (lambda: fa.FlexibleJointArm([fa.Link.flexible(1.0, 1.0, 1.0)],
                                     [fa.ElasticJoint(0.1, 10.0)]),
         r"^links\[0\] = a flexible link is invalid: expected a rigid link"),
    ],
)  # fmt: skip
def test_bad_parameters_are_named(build, match) -> None:
    with pytest.raises(ValueError, match=match):
        build()


def test_a_parameter_of_the_wrong_type_is_named() -> None:
    # (This was a row of the table above while a wrong type was a ValueError; Rust's builder
    # now raises a TypeError naming the field, the type expected and the type given.)
    with pytest.raises(TypeError, match=r"^length must be a number, got str '1'"):
        fa.FlexibleLink(**(BASE | dict(length="1")))


def test_bad_explicit_modal_arrays_are_named() -> None:
    parts = fa.modal_parts(1.0, 1.0, 10.0, 2)
    bad = dict(parts, modal_mass=-np.eye(2))
    with pytest.raises(ValueError, match=r"^modal_mass = an indefinite matrix is invalid"):
        fa.FlexibleLink.from_modal(bad, hub_inertia=0.1, tip_mass=0.1)
    bad = dict(parts, tip_slope=np.ones(3))
    with pytest.raises(ValueError, match=r"^tip_slope = length 3 is invalid"):
        fa.FlexibleLink.from_modal(bad, hub_inertia=0.1)
    bad = dict(parts, nodes=parts["nodes"][::-1].copy())
    with pytest.raises(ValueError, match=r"nodes"):
        fa.FlexibleLink.from_modal(bad)
    bad = dict(parts, modal_stiffness=np.array([[1.0, 2.0], [0.0, 1.0]]))
    with pytest.raises(ValueError, match=r"^links\[0\]\.modal\.modal_stiffness\[1\]\[0\] = 0"):
        fa.PlanarChain([fa.Link.from_modal(bad)])
    with pytest.raises(ValueError, match=r"^links\[0\]\.modal\.modal_masses is not a known"):
        fa.PlanarChain([fa.Link.from_modal(dict(parts, modal_masses=1.0))])


def test_models_without_links_say_so() -> None:
    acro = fa.Acrobot.seed()
    with pytest.raises(ValueError, match="two_link model has no modal data"):
        acro.native.modal_info()
    with pytest.raises(ValueError, match="two_link model has no deformed shape"):
        acro.native.deformed_shape(np.zeros(2), 10)
    arm = fa.FlexibleJointArm.single_link(1.0, 1.0, motor_inertia=0.1, stiffness=50.0)
    with pytest.raises(ValueError, match="flexible_joint_arm model has no modal data"):
        arm.modal_frequencies()
    link = fa.FlexibleLink(**BASE)
    with pytest.raises(ValueError, match=r"k = 1 is invalid"):
        link.deformed_shape(np.zeros(link.nx), 1)
    with pytest.raises(ValueError, match=r"x must have shape \(4,\)"):
        link.deformed_shape(np.zeros(3))
    with pytest.raises(ValueError, match=r"link = 1 is out of range"):
        link.modal_parts(1)


# Shapes, names, info --------------------------------------------------------------------------
def test_deformed_shape_and_names() -> None:
    chain = fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 10.0, modes=2),
                            fa.Link.rigid(1.0, 0.5).passive()])  # fmt: skip
    assert chain.nu == 1 and chain.input_names() == ["tau1"]
    assert chain.state_names()[:4] == ["theta1", "theta2", "delta1_1", "delta1_2"]
    x = np.zeros(chain.nx)
    x[0], x[2] = 0.3, 0.05
    pts = chain.deformed_shape(x, k=20)
    assert pts.shape == (2, 20, 2)
    # Each link starts where the previous one ends; the last point is the tip output (1e-12:
    # the shape is Hermite-interpolated from node tables that hold the tip exactly).
    np.testing.assert_allclose(pts[1, 0], pts[0, -1], atol=1e-12)
    np.testing.assert_allclose(pts[1, -1], chain.output(x, "tip_position"), atol=1e-12)
    link = fa.FlexibleLink(**BASE)
    rest = link.deformed_shape(np.zeros(link.nq), k=3)
    np.testing.assert_allclose(rest[0], [[0, 0], [0, -0.5], [0, -1.0]], atol=1e-15)
    info = link.modal_info()[0]
    assert info["n_modes"] == 3 and info["frequencies"].shape == (3,)
    # Clamped-mass shapes with the payload: frequencies from the loaded cantilever; the
    # first is below the clamped-free one (3.516 sqrt(EI/rho)/L^2 = 11.12 rad/s).
    assert 0 < link.modal_frequencies()[0][0] < 11.12
    arm = fa.FlexibleJointArm.single_link(1.0, 1.0, motor_inertia=0.1, stiffness=50.0)
    assert arm.state_names() == ["theta1", "motor1", "dtheta1", "dmotor1"]
    assert arm.deformed_shape(np.zeros(arm.nx), 2).shape == (1, 2, 2)


def test_positional_and_keyword_construction_agree() -> None:
    a = fa.FlexibleLink(1.0, 1.0, 10.0, 0.1, 0.1, modes=3)
    b = fa.FlexibleLink(**BASE)
    c = fa.FlexibleLink(b.params, tip_mass=0.1)
    x = np.linspace(-0.2, 0.3, b.nx)
    for m in (a, c):
        assert np.array_equal(m.forward_dynamics(x, [0.1]), b.forward_dynamics(x, [0.1]))
    assert b.replace(tip_mass=0.2).params.tip_mass == 0.2


def test_flexible_joint_single_link_equations() -> None:
    # I q1dd + m g lc sin q1 + k (q1 - q2) = 0,  J q2dd - k (q1 - q2) = u  (rounding, 1e-12).
    m, length, k, j, g = 1.2, 0.8, 40.0, 0.05, 9.81
    arm = fa.FlexibleJointArm.single_link(m, length, motor_inertia=j, stiffness=k)
    i_pivot = m * length**2 / 12 + m * (length / 2) ** 2
    x = np.array([0.4, 0.1, 0.3, -0.2])
    xd = arm.forward_dynamics(x, [0.7])
    q1dd = -(m * g * length / 2 * np.sin(0.4) + k * 0.3) / i_pivot
    q2dd = (0.7 + k * 0.3) / j
    np.testing.assert_allclose(xd, [0.3, -0.2, q1dd, q2dd], rtol=1e-12)
    r = fa.rollout(arm, fa.controllers.ZeroInput(), x, dt=1e-3, steps=200)
    assert r.status[0] == "ok"


# Explicit modal arrays: a finite-element link built in Python ---------------------------------
def fe_modal_parts(length, rho, ei, n_modes, n_el=40) -> dict:
    """Cubic Hermite beam elements, clamped at x = 0; `rho(x)`, `ei(x)` callables. Integrals by
    4-point Gauss-Legendre per element (exact for the polynomial degrees met with a linear
    `rho`). Shapes normalized to `int rho phi^2 = int rho` (the uniform builder's scaling)."""
    xs = np.linspace(0, length, n_el + 1)
    ndof = 2 * (n_el + 1)
    gp, gw = np.polynomial.legendre.leggauss(4)
    big_k, big_m = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    quad = []  # (x, weight, dofs, N, N', N'') per Gauss point
    for e in range(n_el):
        x0, h = xs[e], xs[e + 1] - xs[e]
        dofs = np.arange(2 * e, 2 * e + 4)
        for t, w in zip((gp + 1) / 2, gw / 2, strict=True):
            n = np.array([2*t**3 - 3*t**2 + 1, (t**3 - 2*t**2 + t) * h,
                          -2*t**3 + 3*t**2, (t**3 - t**2) * h])  # fmt: skip
            dn = np.array([6*t**2 - 6*t, (3*t**2 - 4*t + 1) * h,
                           -6*t**2 + 6*t, (3*t**2 - 2*t) * h]) / h  # fmt: skip
            ddn = np.array([12*t - 6, (6*t - 4) * h, -12*t + 6, (6*t - 2) * h]) / h**2  # fmt: skip
            x = x0 + h * t
            big_m[np.ix_(dofs, dofs)] += w * h * rho(x) * np.outer(n, n)
            big_k[np.ix_(dofs, dofs)] += w * h * ei(x) * np.outer(ddn, ddn)
            quad.append((x, w * h, dofs, n, dn))
    free = np.arange(2, ndof)
    lam, vec = eigh(big_k[np.ix_(free, free)], big_m[np.ix_(free, free)])
    mass = sum(w * rho(x) for x, w, *_ in quad)
    phi = np.zeros((ndof, n_modes))
    phi[2:] = vec[:, :n_modes] * np.sqrt(mass)
    phi *= np.sign(phi[-2])  # tip deflection > 0
    ints = {k: np.zeros(n_modes) for k in ("a", "c")}
    mm, kk, kc, gram = (np.zeros((n_modes, n_modes)) for _ in range(4))
    axial = lambda s: sum(w * rho(x) * x for x, w, *_ in quad if x > s)  # noqa: E731
    for x, w, dofs, n, dn in quad:
        val, slo = n @ phi[dofs], dn @ phi[dofs]
        ints["a"] += w * rho(x) * val
        ints["c"] += w * rho(x) * x * val
        mm += w * rho(x) * np.outer(val, val)
        kc += w * axial(x) * np.outer(slo, slo)
        gram += w * np.outer(slo, slo)
    kk = phi.T @ big_k @ phi
    return dict(
        length=length, mass=mass,
        first_moment=sum(w * rho(x) * x for x, w, *_ in quad),
        inertia=sum(w * rho(x) * x**2 for x, w, *_ in quad),
        modal_integral=ints["a"], modal_first_moment=ints["c"],
        modal_mass=(mm + mm.T) / 2, modal_stiffness=(kk + kk.T) / 2,
        centrifugal_stiffness=(kc + kc.T) / 2, slope_gram=(gram + gram.T) / 2,
        tip_deflection=phi[-2].copy(), tip_slope=phi[-1].copy(),
        frequencies=np.sqrt(lam[:n_modes]), damping_ratio=np.zeros(n_modes),
        nodes=xs, node_values=phi[0::2].copy(), node_slopes=phi[1::2].copy(),
    )  # fmt: skip


def test_finite_element_link_matches_the_uniform_link() -> None:
    # A uniform beam through the explicit-array path. Cubic elements converge like
    # (beta h)^4: with h = L/40, frequency errors ~1e-9 (mode 1) to ~1e-6 (mode 3, beta = 7.9)
    # relative; bound 1e-5 for the clamped frequencies and for the hub-pinned frequencies of
    # the two models (measured: clamped 2e-9, 1.3e-7, 1.0e-6; hub-pinned 5e-10,
    # 6.4e-8, 6.8e-7).
    parts = fe_modal_parts(1.0, lambda x: 1.0, lambda x: 10.0, 3)
    # Without stiffening: the round trip below is checked at deflections (up to 0.3 m of
    # modal coordinate) where the stiffened linear model's mass matrix is indefinite.
    linear = dict(centrifugal_stiffening=False)
    fe = fa.FlexibleLink.from_modal(parts, hub_inertia=0.1, tip_mass=0.1, **linear)
    uni = fa.FlexibleLink(**(BASE | dict(boundary="clamped_free") | linear))
    clamped = fe.modal_frequencies()[0] / uni.modal_frequencies()[0] - 1
    pinned = fe.natural_frequencies() / uni.natural_frequencies() - 1
    print("FE vs exact modes: clamped", clamped, "hub-pinned", pinned)
    assert np.abs(clamped).max() < 1e-5 and np.abs(pinned).max() < 1e-5
    # The uniform builder's own arrays round-trip bit for bit.
    same = fa.FlexibleLink.from_modal(uni.modal_parts(0), hub_inertia=0.1, tip_mass=0.1, **linear)
    x = np.linspace(0.1, 0.5, uni.nx)
    assert np.array_equal(same.forward_dynamics(x, [0.3]), uni.forward_dynamics(x, [0.3]))


def test_tapered_finite_element_link_simulates() -> None:
    # A link tapering to half its root density and a quarter of its root stiffness: softer at
    # the tip, so its first clamped frequency lies below the uniform root-section beam's.
    taper = fe_modal_parts(1.0, lambda x: 1.0 - 0.5 * x, lambda x: 10.0 * (1 - 0.75 * x), 3)
    link = fa.Link.from_modal(taper, joint_inertia=0.1)
    chain = fa.PlanarChain([link, fa.Link.rigid(0.5, 0.5)], gravity=(0.0, -9.81))
    r = fa.rollout(chain, fa.controllers.ZeroInput(), np.r_[0.5, 0.3, np.zeros(chain.nx - 2)],
                   dt=1e-3, steps=1000, integrator="rosenbrock")  # fmt: skip
    assert r.status[0] == "ok"
    e = [sum(chain.energy(x)) for x in r.x[0, ::100]]
    # Undamped chain: energy drifts only by the integrator's (damping of unresolved modes and
    # third-order) error, < 1e-3 relative over 1 s at 1 ms.
    assert np.ptp(e) < 1e-3 * max(1.0, abs(e[0]))


# Properties -----------------------------------------------------------------------------------
link_params = st.fixed_dictionaries(
    dict(
        length=st.floats(0.2, 3.0),
        linear_density=st.floats(0.1, 10.0),
        flexural_rigidity=st.floats(0.5, 1e3),
        hub_inertia=st.floats(0.0, 1.0),
        tip_mass=st.floats(0.0, 2.0),
        tip_inertia=st.floats(0.0, 0.05),
        modes=st.integers(1, 5),
        boundary=st.sampled_from(["clamped_free", "clamped_mass"]),
    )
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=link_params, seed=st.integers(0, 2**32 - 1))
def test_mass_matrix_is_spd(p, seed) -> None:
    # For deflections within the small-deflection range (|w| <= 5 % of L per mode) the mass
    # matrix of the single link and of a two-link chain is symmetric positive definite: for
    # the linear link (without centrifugal stiffening, which is not a sum of squares: with no
    # hub inertia it makes the matrix indefinite at these deflections) and for the link with
    # the second-order terms (the whole kinetic energy of the shortened beam), with their
    # second-order or their exact kinematics.
    rng = np.random.default_rng(seed)
    link = fa.FlexibleLink(**p, centrifugal_stiffening=False)
    full = fa.FlexibleLink(**p, second_order=True)
    exact = fa.FlexibleLink(**p, second_order=True, exact_kinematics=True)
    first = fa.Link.flexible(
        p["length"], p["linear_density"], p["flexural_rigidity"], modes=p["modes"],
        tip_mass=p["tip_mass"], joint_inertia=p["hub_inertia"],
    )  # fmt: skip
    chain = fa.PlanarChain([first, fa.Link.flexible(1.0, 1.0, 10.0, modes=2, tip_mass=0.1)])
    for model, nj in ((link, 1), (full, 1), (exact, 1), (chain, 2)):
        scale = p["length"]
        q = np.concatenate([rng.uniform(-np.pi, np.pi, nj),
                            rng.uniform(-0.05, 0.05, model.nq - nj) * scale])  # fmt: skip
        if model is exact:
            # Mode k's slope grows as k: amplitudes falling as 1/k^2 keep |w'| < 1, the range
            # of the exact kinematics (where the shortening sqrt(1 - w'^2) - 1 is real).
            q[nj:] /= np.arange(1, model.nq - nj + 1) ** 2
        m = model.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0


def test_exact_kinematics_needs_second_order() -> None:
    with pytest.raises(ValueError, match="exact_kinematics"):
        fa.FlexibleLink(1.0, 1.0, 10.0, 0.1, 0.1, exact_kinematics=True)


@settings(max_examples=30, deadline=None)
@given(p=link_params)
def test_rigid_limit_is_the_rigid_pendulum(p) -> None:
    # With EI so large that the first clamped frequency w_1 is >= 1e3 times both the pendulum
    # frequency w_p and sqrt(g / L), the slowest mode of the linearization hanging at rest
    # under gravity is the rigid pendulum's w_p = sqrt(g S / J_T). The flexibility lowers it by
    # the static condensation of the modes: ~(w_p / w_1)^2 from the inertial coupling plus
    # ~g a^2 / (K S) ~ 1.2 g / (w_1^2 L) from the gravity coupling, together <= ~2e-6; bound
    # 1e-5 relative.
    g, length, rho = 9.81, p["length"], p["linear_density"]
    m_p, j_p, j_h = p["tip_mass"], p["tip_inertia"], p["hub_inertia"]
    j_total = j_h + rho * length**3 / 3 + m_p * length**2 + j_p
    s = rho * length**2 / 2 + m_p * length
    w_p = np.sqrt(g * s / j_total)
    w_1 = 1e3 * max(w_p, np.sqrt(g / length))
    # Clamped-free first frequency 3.516 sqrt(EI / (rho L^4)), lowered by a tip mass: size EI
    # with the link mass plus four times the payload (an upper bound of the loading).
    ei = (w_1 / 3.516) ** 2 * (rho + 4 * m_p / length) * length**4
    link = fa.FlexibleLink(**(p | dict(flexural_rigidity=ei, gravity=g)))
    w = link.natural_frequencies()
    assert abs(w[0] / w_p - 1) < 1e-5
    # And the rigid one-link chain with the same mass distribution has exactly w_p.
    body = fa.Link.rigid(rho * length, length, length / 2, rho * length**3 / 12,
                         joint_inertia=j_h, tip_mass=m_p, tip_inertia=j_p)  # fmt: skip
    rigid = fa.PlanarChain([body])
    np.testing.assert_allclose(rigid.natural_frequencies(), [w_p], rtol=1e-12)


def test_rigid_limit_trajectory_approaches_the_rigid_model() -> None:
    # A stiff link (first clamped mode ~1e3 x the pendulum frequency) swinging under gravity
    # from 1 rad: integrated by the stiff method at 1 ms, its hub angle follows the rigid
    # pendulum (RK4 at 1 ms) to within the quasi-static deflection angle, measured 3.4e-7 rad;
    # bound 1e-4 rad over 2 s (the stiff link's high modes, ~3e3 rad/s, rule out RK4 at 1 ms).
    p = dict(length=1.0, linear_density=1.0, hub_inertia=0.1, tip_mass=0.2, modes=2)
    flex = fa.FlexibleLink(**p, flexural_rigidity=5e5, gravity=9.81, boundary="clamped_mass")
    rigid = fa.PlanarChain([fa.Link.rigid(1.0, 1.0, 0.5, 1 / 12, joint_inertia=0.1,
                                          tip_mass=0.2)])  # fmt: skip
    x0f = np.zeros(flex.nx)
    x0f[0] = 1.0
    a = fa.rollout(flex, fa.controllers.ZeroInput(), x0f, dt=1e-3, steps=2000,
                   integrator="rosenbrock")  # fmt: skip
    b = fa.rollout(rigid, fa.controllers.ZeroInput(), [1.0, 0.0], dt=1e-3, steps=2000)
    err = np.abs(a.x[0, :, 0] - b.x[0, :, 0]).max()
    print("stiff link vs rigid pendulum, max |dtheta| over 2 s:", err)
    assert err < 1e-4


def test_damping_ratio_overrides_explicit_modal_parts() -> None:
    # replace(damping_ratio=...) must act on a link built from explicit modal arrays too.
    parts = fa.modal_parts(1.0, 1.0, 10.0, 2, boundary="clamped_mass", tip_mass=0.1)
    undamped = fa.FlexibleLink.from_modal(parts, hub_inertia=0.1, tip_mass=0.1)
    damped = undamped.replace(damping_ratio=0.2)
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.1, 0.0])  # a modal rate: damping acts on it
    assert undamped.dissipated_power(x) == 0.0
    assert damped.dissipated_power(x) > 0.0
