"""The analysis layer on the native flexible models (issue 4).

The link is docs/design.md's example: L = 1 m, rho = 1 kg/m, EI = 10 N m^2, hub inertia 0.1 kg m^2,
tip mass 0.1 kg, horizontal (gravity 0), clamped-mass assumed modes, undamped or with 1 %
modal damping.  Exact continuum references (`beam_exact`) are independent of the Rust basis.
Every tolerance says where it comes from; the measured values are in the comments and in the
"Flexible link" section of `flexarm.analysis`'s docstring.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from beam_exact import (
    clamped_mass_roots,
    critical_alpha_exact,
    hub_pinned_roots,
    omega,
    point_zero_roots,
)
from matplotlib import image

import flexarm as fa
from flexarm import analysis

L, RHO, EI, J_HUB, M_TIP = 1.0, 1.0, 10.0, 0.1, 0.1
MU, MU_H = M_TIP / (RHO * L), J_HUB / (RHO * L**3)
J_RIGID = J_HUB + RHO * L**3 / 3 + M_TIP * L**2  # 0.5333 kg m^2: hub + beam + payload
ZETA = 0.01
ALPHA = {"joint": 0.0, "tip_angle": 1.0, "reflected_tip": -1.0}


def link(modes: int = 3, zeta: float = 0.0) -> fa.FlexibleLink:
    return fa.FlexibleLink(
        length=L, linear_density=RHO, flexural_rigidity=EI, hub_inertia=J_HUB, tip_mass=M_TIP,
        modes=modes, damping_ratio=zeta,
    )  # fmt: skip


def rest(model) -> np.ndarray:
    return np.zeros(model.nx)


def zeros_of(model, output: str) -> np.ndarray:
    z = analysis.transmission_zeros(analysis.linearize(model, rest(model), 0.0, outputs=[output]))
    return z[np.argsort(np.abs(z), kind="stable")]


def upper(z: np.ndarray) -> np.ndarray:
    """The zeros with Im > 0, ascending in Im (one of each conjugate pair)."""
    return np.sort_complex(z[z.imag > 0] * -1j) * 1j


# ---------------------------------------------------------------------------------------------
# Zeros, relative degree and zero-dynamics verdicts of the three classic outputs
# ---------------------------------------------------------------------------------------------
def test_joint_zeros_are_the_clamped_mass_frequencies() -> None:
    # With the hub locked the modal equations are M22 dd + K22 d = 0 in the clamped-mass basis,
    # which diagonalizes both: the joint zeros are the model's clamped frequencies to rounding
    # (measured 2.2e-15 relative), and those are the exact clamped-mass roots to the accuracy of
    # the Rust root solver (measured 4.4e-16).  Undamped: on the imaginary axis.
    model = link(5)
    z = zeros_of(model, "joint")
    assert z.size == 2 * 5
    assert np.abs(z.real).max() < 1e-12 * np.abs(z).max()
    w_model = model.modal_frequencies()[0]
    w_exact = omega(clamped_mass_roots(5, MU), L, RHO, EI)
    np.testing.assert_allclose(upper(z).imag, w_model, rtol=1e-12)
    np.testing.assert_allclose(w_model, w_exact, rtol=1e-10)
    # The exact point(0) problem of beam_exact is the same clamped-mass problem.
    np.testing.assert_allclose(omega(point_zero_roots(5, 0.0, MU, "imag"), L, RHO, EI), w_exact,
                               rtol=1e-10)  # fmt: skip
    rd = analysis.relative_degree(analysis.linearize(model, rest(model), outputs=["joint"]))
    assert rd.orders == (2,) and rd.well_defined
    assert analysis.relative_degree_at(model, rest(model), "joint").orders == (2,)


def test_joint_zeros_with_light_damping_are_the_damped_clamped_poles() -> None:
    # Modal damping 2 zeta w m_i on the clamped-mass modes: the zeros are the damped clamped
    # poles -zeta w +- j w sqrt(1 - zeta^2) (measured 1.0e-15 relative), in the left half plane.
    model = link(3, ZETA)
    w = model.modal_frequencies()[0]
    expect = -ZETA * w + 1j * w * np.sqrt(1 - ZETA**2)
    np.testing.assert_allclose(upper(zeros_of(model, "joint")), expect, rtol=1e-10)


def test_tip_angle_zeros_are_real_pairs_non_minimum_phase() -> None:
    # The tip output has real pairs +-sigma.  With the tip held (u(L) = 0) the payload and the
    # hub inertia drop out: exact sigma_1 = 35.3753 rad/s, sigma_2 = 191.165 rad/s.  Five modes
    # give +-35.3731 (6e-5 low), +-209.05 and +-253.64 (not converged) and a complex quadruple
    # 300.7 +- 344.1 j (spurious: see the convergence test).
    model = link(5)
    z = zeros_of(model, "tip_angle")
    real = np.sort(z[(np.abs(z.imag) < 1e-9 * np.abs(z)) & (z.real > 0)].real)
    sigma = omega(point_zero_roots(2, 1.0, MU, "real"), L, RHO, EI)
    np.testing.assert_allclose(sigma, [35.37527, 191.16505], rtol=1e-6)
    assert abs(real[0] / sigma[0] - 1) < 1e-4  # measured 6.2e-5
    assert np.any(np.isclose(z, -real[0], rtol=1e-9))  # the mirror image: +-sigma
    rd = analysis.relative_degree(analysis.linearize(model, rest(model), outputs=["tip_angle"]))
    assert rd.orders == (2,) and rd.well_defined
    # With 1 % damping (3 modes) the real pair splits asymmetrically, -33.522 and +37.347
    # (measured), still one zero in the right half plane.
    damped = zeros_of(link(3, ZETA), "tip_angle")
    real_d = np.sort(damped[np.abs(damped.imag) < 1e-9 * np.abs(damped).max()].real)
    # [-33.522, 37.347] is a regression pin (measured when the test was written, to 1e-3).
    # Independent of the transmission-zero code (a staircase reduction): the QZ eigenvalues of
    # the whole Rosenbrock pencil [[A, B], [C, 0]] - s [[I, 0], [0, 0]], the infinite ones
    # (|beta| ~ 0) dropped; the real ones agree to 1e-8 relative (QZ backward error on an
    # 9x9 pencil scaled ~1e4).
    damped_model = link(3, ZETA)
    sys = analysis.linearize(damped_model, rest(damped_model), outputs=["tip_angle"])
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    n = a.shape[0]
    pencil = np.block([[a, b], [c, np.zeros((1, 1))]])
    e = np.zeros((n + 1, n + 1))
    e[:n, :n] = np.eye(n)
    alpha, beta = scipy.linalg.eigvals(pencil, e, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-9 * np.abs(alpha).max()
    qz = alpha[finite] / beta[finite]
    real_qz = np.sort(qz[np.abs(qz.imag) < 1e-9 * np.abs(qz).max()].real)
    np.testing.assert_allclose(real_qz, real_d, rtol=1e-8)
    np.testing.assert_allclose(real_d, [-33.522, 37.347], atol=1e-3)
    # The exact tip problem has no zero on the imaginary axis below 1000 rad/s (b < 10).
    assert omega(point_zero_roots(1, 1.0, MU, "imag"), L, RHO, EI).min(initial=np.inf) > 1000


def test_reflected_tip_zeros_match_the_exact_problem() -> None:
    # Reflected tip: u(L) = 2 L u'(0); imaginary-axis zeros 6.4726, 63.182, 173.93 rad/s exact;
    # five clamped-mass modes reproduce the lowest three to 1e-5 (measured -4.8e-8, 2.7e-7,
    # -6.6e-7).
    model = link(5)
    z = zeros_of(model, "reflected_tip")
    assert np.abs(z.real).max() < 1e-12 * np.abs(z).max()
    exact = omega(point_zero_roots(3, -1.0, MU, "imag"), L, RHO, EI)
    np.testing.assert_allclose(upper(z).imag[:3], exact, rtol=1e-5)
    assert point_zero_roots(1, -1.0, MU, "real").size == 0  # no real zeros in the continuum
    assert analysis.relative_degree_at(model, rest(model), "reflected_tip").orders == (2,)


@pytest.mark.parametrize(
    ("output", "undamped", "damped"),
    [
        ("joint", "marginal", "minimum-phase"),
        ("reflected_tip", "marginal", "minimum-phase"),
        ("tip_angle", "non-minimum-phase", "non-minimum-phase"),
    ],
)
def test_zero_dynamics_verdicts(output: str, undamped: str, damped: str) -> None:
    # The three outputs are linear in q (zero_dynamics checks that).  The eigenvalues of the
    # linearized zero dynamics (central differences; bound 1e-6 relative to the largest zero,
    # measured <= 5.4e-14) are the zeros.
    for zeta, verdict in ((0.0, undamped), (ZETA, damped)):
        model = link(3, zeta)
        zd = analysis.zero_dynamics(model, rest(model), output)
        assert zd.verdict() == verdict
        ev = zd.eigenvalues()
        z = zeros_of(model, output)
        for lam in z:
            assert np.min(np.abs(ev - lam)) < 1e-6 * np.abs(z).max()


def test_degenerate_outputs_raise() -> None:
    # tip y of the horizontal link at rest is stationary to first order (C = 0, exactly: the
    # dual-number Jacobian gives 0); a square 2x2 chain with the same output twice has a
    # Rosenbrock matrix singular for every s.
    model = link(3)
    sys = analysis.linearize(model, rest(model), outputs=["tip_position"])
    tip_y = analysis.combine_outputs(sys, [[0.0, 1.0]], names=["tip_y"])
    with pytest.raises(analysis.DegenerateSystemError, match="identically zero"):
        analysis.transmission_zeros(tip_y)
    chain = fa.PlanarChain(
        [fa.Link.flexible(L, RHO, EI, modes=2), fa.Link.rigid(1.0, 0.5)], gravity=(0.0, 0.0)
    )
    x0 = rest(chain) + np.r_[0.3, 0.2, np.zeros(chain.nx - 2)]
    twice = analysis.linearize(chain, x0, outputs=["joint:0", "joint:0"])
    with pytest.raises(analysis.DegenerateSystemError, match="every s"):
        analysis.transmission_zeros(twice)


# ---------------------------------------------------------------------------------------------
# Convergence with the number of modes
# ---------------------------------------------------------------------------------------------
def test_tip_zero_convergence_tells_converged_from_spurious() -> None:
    # modes 2..8: the lowest pair +-35.375 converges (8 vs 7 modes: 35.37537 vs 35.37503, 1e-5;
    # exact 35.37527, 3e-6 off); the second pair wanders 98.0, (complex), 169.4, 209.0, 188.1,
    # 192.4, 190.7 (exact 191.165), within 1 % between 7 and 8 modes but not 0.1 %; complex
    # quadruples (e.g. 438.9 +- 120.0 j, 535.5 +- 544.1 j, 517.7 +- 1189.7 j at 8 modes)
    # move by far more than 1 % as modes are added: spurious.
    conv = analysis.zero_convergence(link, rest, "tip_angle", range(2, 9), rtol=1e-3)
    assert conv.n_modes.tolist() == list(range(2, 9))
    np.testing.assert_allclose(np.sort(conv.converged.real), [-35.3752, 35.3752], rtol=1e-5)
    assert np.all(conv.converged.imag == 0)
    assert conv.spurious.size == 14
    quad = conv.spurious[np.abs(conv.spurious.imag) > 1e-6]
    assert quad.size == 12 and np.all(np.abs(quad.real) > 400)
    loose = analysis.zero_convergence(link, rest, "tip_angle", range(2, 9), rtol=1e-2)
    second = np.sort(np.abs(loose.converged))[2:]
    np.testing.assert_allclose(second, [190.68, 190.68], rtol=1e-4)
    assert abs(second[0] / 191.16505 - 1) < 5e-3  # measured 2.5e-3


def test_joint_and_reflected_zero_convergence() -> None:
    # Joint: the clamped-mass frequencies are exact for every mode count: all converged
    # (the spurious set is only the highest mode of the richest model, absent before).
    conv = analysis.zero_convergence(link, rest, "joint", range(2, 9), rtol=1e-9)
    assert conv.converged.size == 14 and conv.spurious.size == 2
    # Reflected tip: lowest 6.47265, 63.1816, 173.934 rad/s converged to 1e-6 at 8 modes.
    conv = analysis.zero_convergence(link, rest, "reflected_tip", range(2, 9), rtol=1e-6)
    exact = omega(point_zero_roots(3, -1.0, MU, "imag"), L, RHO, EI)
    np.testing.assert_allclose(upper(conv.converged).imag[:3], exact, rtol=1e-6)


# ---------------------------------------------------------------------------------------------
# Output redefinition: point(alpha) sweep and the critical alpha
# ---------------------------------------------------------------------------------------------
CRITICAL = {2: 0.7981194, 3: 0.7990905, 4: 0.7989915, 5: 0.7990094, 6: 0.7990049, 7: 0.7990063,
            8: 0.7990057}  # fmt: skip


def test_point_sweep_and_critical_alpha() -> None:
    model = link(3)
    alphas = np.linspace(-1.0, 1.0, 21)
    sweep = analysis.output_point_sweep(model, rest(model), alphas)
    # minimum phase (marginal, undamped) up to alpha = 0.7, non-minimum phase from 0.8 on
    assert sweep.non_minimum_phase.tolist() == [False] * 18 + [True] * 3
    a_c = analysis.critical_alpha(model, rest(model), xtol=1e-10)
    # The first two imaginary pairs collide near 35 rad/s and leave as a complex quadruple
    # (the exact problem does the same): just below a_c two pairs ~34.8j, 35.1j, just above
    # a quadruple +-0.56 +- 34.96 j.
    below = analysis.point_zeros(model, rest(model), a_c - 1e-4)
    above = analysis.point_zeros(model, rest(model), a_c + 1e-4)
    assert np.abs(below.real).max() < 1e-7 * np.abs(below).max()
    assert above[:4].real.max() > 0.1 and np.all(np.abs(np.abs(above[:4].imag) - 35) < 1)


def test_critical_alpha_converges_with_modes() -> None:
    # Exact (continuum) a_c = 0.7990059 (collision at 34.961 rad/s).  Measured for modes 2..8
    # (CRITICAL): errors -8.9e-4, 8.5e-5, -1.4e-5, 3.5e-6, -1.1e-6, 3.8e-7, -1.5e-7, alternating
    # and shrinking ~3.5x per mode (Rayleigh-Ritz).  The bisection itself is good to ~1e-9
    # (xtol; the real part opens like 56 sqrt(alpha - a_c)).  With 1 % damping the crossing
    # into the right half plane comes earlier, a_c = 0.76514 (8 modes).
    a_exact, b = critical_alpha_exact(MU)
    assert abs(a_exact - 0.7990059) < 1e-6 and abs(omega(b, L, RHO, EI) - 34.961) < 1e-2
    measured = {}
    for n in range(2, 9):
        model = link(n)
        measured[n] = analysis.critical_alpha(model, rest(model), xtol=1e-9)
        assert abs(measured[n] - CRITICAL[n]) < 1e-7  # table rounded to 1e-7
    err = np.array([measured[n] - a_exact for n in range(2, 9)])
    assert np.all(np.abs(err[1:]) < np.abs(err[:-1]))  # monotone in |error|
    assert np.all(np.sign(err[1:]) == -np.sign(err[:-1]))  # alternating
    assert abs(err[0]) < 1e-3 and abs(err[-1]) < 3e-7
    damped = link(8, ZETA)
    assert abs(analysis.critical_alpha(damped, rest(damped), xtol=1e-9) - 0.76514) < 1e-4


# ---------------------------------------------------------------------------------------------
# High-gain static output feedback
# ---------------------------------------------------------------------------------------------
def test_high_gain_tip_feedback_goes_to_the_rhp_zeros() -> None:
    # u = -g tip_angle: the loop is unstable from g ~ 46 N m/rad (undamped) and the finite
    # branches end on the zeros, among them the right half plane +35.32.  Three modes:
    # C A B = -0.103 < 0 (the sign of the tip's high-frequency gain alternates with the mode
    # count, a truncation artefact), so one infinite branch leaves along +real.  At g = 1e10
    # the finite branches are within 1e-3 relative of the zeros (measured 1.9e-5).
    model = link(3)
    sys = analysis.linearize(model, rest(model), outputs=["tip_angle"])
    locus = analysis.high_gain_locus(sys, g_min=1e-2, g_max=1e10, num=400)
    assert locus.converged(rtol=1e-3)
    rhp = locus.zeros[locus.zeros.real > 1.0]
    assert np.any(np.isclose(rhp, 35.323, rtol=1e-4))
    fin = locus.final[locus.to_zero >= 0]
    assert np.min(np.abs(fin - 35.323)) < 1e-3 * 35.323
    max_re = locus.branches.real.max(axis=1)
    g_unstable = locus.gains[np.argmax(max_re > 1e-6)]
    assert 30 < g_unstable < 60  # measured 46.3
    assert locus.hf_gain < 0 and locus.final.real.max() > 1e4


@pytest.mark.parametrize("output", ["joint", "reflected_tip"])
def test_high_gain_collocated_feedback_stays_stable(output: str) -> None:
    # Joint (and reflected tip): every branch stays in the closed left half plane for every
    # gain: undamped on the imaginary axis up to rounding (measured max Re 3.6e-14 (joint),
    # 2.9e-12 (reflected tip) 1/s), with 1 % damping strictly inside (max Re -3.4e-9, -8.0e-9
    # at the smallest gain, where the rigid pair is barely damped through the flexible modes).
    # The finite branches end on the zeros.
    for zeta, bound in ((0.0, 1e-9), (ZETA, 0.0)):
        model = link(3, zeta)
        sys = analysis.linearize(model, rest(model), outputs=[output])
        locus = analysis.high_gain_locus(sys, g_min=1e-2, g_max=1e8, num=300)
        assert locus.branches.real.max() <= bound
        assert locus.converged(rtol=1e-3)
        assert locus.hf_gain > 0


# ---------------------------------------------------------------------------------------------
# Spillover of a rigid-model design evaluated on the three-mode model
# ---------------------------------------------------------------------------------------------
def _rigid_lqr() -> np.ndarray:
    """LQR on the rigid link J theta'' = u (J = hub + beam + payload), Q = diag(100, 1), R = 1:
    u = -K [theta, theta']."""
    K, _, _ = control.lqr([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0 / J_RIGID]], np.diag([100, 1]), 1)
    return np.asarray(K)


def _spillover(sensor: str, zeta: float, K: np.ndarray):
    """The closed loop on the 3-mode link in modal coordinates (rigid mode first) with the
    rigid design reading ``sensor`` and its rate as theta and theta'."""
    model = link(3, zeta)
    x, nq = rest(model), model.nq
    modes = analysis.modal_analysis_at(model, x)
    A, _ = model.linearization(x, [0.0])
    M = model.mass_matrix(np.zeros(nq))
    c = model.output_jacobian(x, sensor)[0, :nq]
    Am, Bm, Cm, T = analysis.modal_state_space(
        modes, model.input_matrix(np.zeros(nq)), np.vstack([c, 0 * c]), np.vstack([0 * c, c]),
        D=-M @ A[nq:, nq:],
    )  # fmt: skip
    assert np.allclose(T @ Am, A @ T, atol=1e-8)  # the modal model is the linearization
    phi0 = modes.shapes[0, 0]  # rigid mode: theta = phi0 eta_0, phi0 = 1 / sqrt(J)
    assert modes.rigid[0] and abs(phi0 - 1 / np.sqrt(J_RIGID)) < 1e-12
    rep = analysis.spillover_analysis(
        Am, Bm, Cm, reduced=2, K_r=K * phi0, state_map=np.eye(2) / phi0
    )
    return rep, modes, Bm, Cm


def test_rigid_lqr_with_tip_measurement_is_destabilized_by_spillover() -> None:
    K = _rigid_lqr()  # K = [10, 3.416]: design poles -3.202 +- 2.915 j
    np.testing.assert_allclose(K, [[10.0, 3.41565]], rtol=1e-5)
    for zeta, unstable_modes in ((ZETA, [20.38]), (0.0, [20.38, 176.69])):
        rep, modes, Bm, Cm = _spillover("tip_angle", zeta, K)
        design = np.roots([J_RIGID, K[0, 1], K[0, 0]])
        np.testing.assert_allclose(np.sort_complex(rep.design), np.sort_complex(design), rtol=1e-9)
        assert not rep.stable
        # The unstable pairs grow out of the first (and, undamped, the third) hub-pinned mode:
        # measured 4.39 +- 20.63 j with damping; undamped 4.82 +- 20.53 j and 0.635 +- 176.69 j.
        # The second mode (64.49 rad/s) stays stable.
        bad = rep.destabilized_modes()
        np.testing.assert_allclose(np.abs(bad.imag), unstable_modes, rtol=1e-3)
        # Balas: removing either coupling leaves the design poles plus the open-loop residual
        # poles (block triangular), so it takes both control spillover (B_e u) and observation
        # spillover (C_e x_e) to destabilize.
        assert rep.unstable("no_control_spillover").size == 0
        assert rep.unstable("no_observation_spillover").size == 0
        assert "either" in rep.diagnosis
        # First order in the rate gain kd, mode k moves by -kd b_k c_k / 2 (b_k: mass-normalized
        # modal input = control spillover; c_k: tip-rate participation = observation spillover):
        # destabilized where b_k c_k < 0, the tip swinging against the hub.  Measured
        # b c = -2.869, +1.262, -0.372 (modes 1-3): modes 1 and 3.  The rigid mode has
        # b0 c0 = 1 / J > 0.
        bc = Bm[3::2, 0] * Cm[1, 3::2]
        # Independent of `modal_analysis_at` / `modal_state_space`: mass-normalized modes of
        # the model's own M and K = -M A_qq by a symmetric generalized eigensolver; b_k c_k is
        # invariant under the modes' signs (1e-8: eigenvector rounding of a 4x4 problem).
        plant = link(3, zeta)
        nq = plant.nq
        m_q = plant.mass_matrix(np.zeros(nq))
        a_full, _ = plant.linearization(rest(plant), [0.0])
        _, phi = scipy.linalg.eigh(-m_q @ a_full[nq:, :nq], m_q)
        c_tip = plant.output_jacobian(rest(plant), "tip_angle")[0, :nq]
        b_q = plant.input_matrix(np.zeros(nq))[:, 0]
        np.testing.assert_allclose(bc, (phi.T @ b_q * (c_tip @ phi))[1:], rtol=1e-8)
        # [-2.8686, 1.2624, -0.37177] is a regression pin of these products (measured when
        # the test was written, 5 significant digits, 1e-4).
        np.testing.assert_allclose(bc, [-2.8686, 1.2624, -0.37177], rtol=1e-4)
        assert abs(Bm[1, 0] * Cm[1, 1] - 1 / J_RIGID) < 1e-12
        if zeta == 0.0:  # predicted +4.90 1/s for mode 1, measured 4.82: within 5 %
            shift = -K[0, 1] * bc[0] / 2
            assert abs(rep.unstable()[-1].real / shift - 1) < 0.05


def test_rigid_lqr_with_joint_measurement_stays_stable() -> None:
    # Collocated: b_k c_k = phi_k(0)^2 >= 0 for every mode, the PD is passive; stable undamped
    # and damped for the design gain and 10x, 100x it (max Re measured -0.215, -0.461, -0.0496
    # 1/s undamped; -2.00, -0.592, -0.143 with 1 % damping).
    for scale in (1.0, 10.0, 100.0):
        for zeta in (0.0, ZETA):
            rep, _, Bm, Cm = _spillover("joint", zeta, scale * _rigid_lqr())
            assert rep.stable, rep.full
            assert np.all(Bm[3::2, 0] * Cm[1, 3::2] > 0)


# ---------------------------------------------------------------------------------------------
# Modal analysis and plots
# ---------------------------------------------------------------------------------------------
def test_modal_analysis_matches_natural_frequencies_and_hub_pinned_roots() -> None:
    # modal_analysis_at (eigh of K, M) vs the model's eigenvalues of A: same problem, 1e-10.
    # vs the exact hub-pinned roots: Rayleigh-Ritz bounds from above; 5 clamped-mass modes
    # are within 1e-4, 1e-4, 1e-4 on the first three (measured 1.3e-7, 2.0e-7, 1.9e-7).
    model = link(5)
    md = analysis.modal_analysis_at(model, rest(model))
    assert md.rigid.tolist() == [True] + [False] * 5
    np.testing.assert_allclose(md.omega[1:], model.natural_frequencies(), rtol=1e-10)
    exact = omega(hub_pinned_roots(3, MU_H, MU), L, RHO, EI)
    err = md.omega[1:4] / exact - 1
    assert np.all(err > -1e-12) and np.all(err < 1e-4)
    np.testing.assert_allclose(exact, [20.38297, 64.49068, 176.69044], rtol=1e-6)


def _check_png(path) -> None:
    assert path.exists() and path.stat().st_size > 1000
    img = image.imread(path)
    assert img.ndim == 3 and min(img.shape[:2]) > 100
    assert float(np.std(img)) > 0.01  # not blank


def test_mode_shape_plot_and_fields(tmp_path) -> None:
    model = link(3)
    w, base, fields = analysis.mode_shapes(model, rest(model), 4)
    assert fields.shape == (4, 1, 50, 2)
    # The rigid mode is a rotation about the hub: displacement proportional to the radius
    # (central difference of deformed_shape: O(eps^2) = 1e-12 exact for a rotation).
    r = np.linalg.norm(base[0], axis=1)
    d = np.linalg.norm(fields[0, 0], axis=1)
    np.testing.assert_allclose(d, r / np.sqrt(J_RIGID), atol=1e-8)
    # Hub-pinned modes: the hub (first point) does not move; the first has one node (a sign
    # change of the transverse displacement along the link), the second two.
    for j, nodes in ((1, 1), (2, 2)):
        t = fields[j, 0, 1:, 0]  # link along -y at rest: transverse is x
        assert abs(fields[j, 0, 0]).max() < 1e-9
        assert np.sum(np.diff(np.sign(t[np.abs(t) > 1e-6 * np.abs(t).max()])) != 0) == nodes
    p = tmp_path / "modes.png"
    fig = analysis.plot_mode_shapes(model, rest(model), 4, p)
    _check_png(p)
    assert len(fig.axes[0].get_legend().get_texts()) == 4
    chain = fa.PlanarChain(
        [fa.Link.flexible(L, RHO, EI, modes=2), fa.Link.rigid(1.0, 0.5)], gravity=(0.0, 0.0)
    )
    p2 = tmp_path / "modes_chain.png"
    analysis.plot_mode_shapes(chain, rest(chain) + np.r_[0.0, 0.8, np.zeros(6)], 3, p2)
    _check_png(p2)


def test_pzmap_and_root_locus_pngs(tmp_path) -> None:
    model = link(3)
    sys = analysis.linearize(model, rest(model), outputs=["tip_angle"])
    p = tmp_path / "pz_tip.png"
    analysis.plot_pzmap(sys, p, title="flexible link, tip angle: poles and zeros")
    _check_png(p)
    p2 = tmp_path / "rl_tip.png"
    analysis.plot_root_locus(sys, p2, g_min=1e-2, g_max=1e10, num=300)
    _check_png(p2)


# ---------------------------------------------------------------------------------------------
# Exact Jacobians against central differences, every model and output
# ---------------------------------------------------------------------------------------------
MODELS = {
    "flexible_link": lambda: link(3, ZETA),
    "chain_flexible_rigid": lambda: fa.PlanarChain(
        [fa.Link.flexible(L, RHO, EI, modes=2, damping_ratio=0.02), fa.Link.rigid(1.0, 0.5)],
        actuated=[True, True],
    ),
    "chain_rigid_flexible_passive": lambda: fa.PlanarChain(
        [fa.Link.rigid(1.0, 0.5), fa.Link.flexible(L, RHO, EI, modes=2, tip_mass=0.1)],
        actuated=[True, False],
    ),
    "flexible_joint_arm": lambda: fa.FlexibleJointArm(
        [fa.Link.rigid(1.0, 1.0), fa.Link.rigid(1.0, 0.5)],
        [fa.ElasticJoint(0.1, 50.0, 0.1), fa.ElasticJoint(0.1, 30.0)],
    ),
    "two_link_arm": lambda: fa.TwoLinkArm(m1=1.0, l1=1.0, lc1=0.5, I1=0.1, b1=0.05),
}
OUTPUTS = ["joint", "tip_position", "tip_angle", "reflected_tip", "point:0.5", "point:-0.3:0"]


def _central(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of ``fun`` at ``x``, columns along the unit vectors."""
    cols = [(np.asarray(fun(x + h * e)) - np.asarray(fun(x - h * e))) / (2 * h)
            for e in np.eye(x.size)]  # fmt: skip
    return np.column_stack(cols)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_jacobians_match_central_differences(name: str) -> None:
    # Dual numbers are exact; central differences with step h = 1e-6 err by ~h^2 |f'''| +
    # eps |f| / h.  Bound: 1e-6 relative to max(1, largest entry); measured <= 4.4e-9 (A of the
    # chain with a passive flexible link, entries up to 6e4) and <= 1.4e-10 for the outputs.
    model = MODELS[name]()
    rng = np.random.default_rng(7)
    nq = model.nq
    for _ in range(3):
        x = np.concatenate(
            [
                rng.uniform(-np.pi, np.pi, model.n_joints),
                rng.uniform(-0.05, 0.05, nq - model.n_joints),
                rng.uniform(-2.0, 2.0, nq),
            ]
        )
        u = rng.uniform(-1.0, 1.0, model.nu)
        A, B = model.linearization(x, u)
        A_fd = _central(lambda xx, u=u: model.forward_dynamics(xx, u), x)
        B_fd = _central(lambda uu, x=x: model.forward_dynamics(x, uu), u)
        assert np.abs(A - A_fd).max() <= 1e-6 * max(1.0, np.abs(A).max())
        assert np.abs(B - B_fd).max() <= 1e-6 * max(1.0, np.abs(B).max())
        for out in OUTPUTS:
            C = model.output_jacobian(x, out)
            C_fd = _central(lambda xx, out=out: model.output(xx, out), x)
            assert C.shape == C_fd.shape
            assert np.abs(C - C_fd).max() <= 1e-6 * max(1.0, np.abs(C).max()), out


# ---------------------------------------------------------------------------------------------
# Nonlinear zero dynamics
# ---------------------------------------------------------------------------------------------
def test_reflected_tip_zero_dynamics_stay_bounded() -> None:
    # Hold reflected_tip = 0 and start the internal (modal) motion at 1 mm in every mode: over
    # 5 s (30 periods of the slowest zero, 6.47 rad/s) the modal coordinates stay below 1.5x
    # their start undamped (measured 1.19x) and decay with 1 % damping (last 0.25 s: 0.88x).
    for zeta, bound_end in ((0.0, 1.5), (ZETA, 1.0)):
        zd = analysis.zero_dynamics(link(3, zeta), np.zeros(8), "reflected_tip")
        eta0 = np.full(zd.n_eta, 1e-3)
        res = zd.simulate(eta0, np.zeros(zd.n_eta), (0.0, 5.0), t_eval=np.linspace(0, 5, 1001))
        assert res.status == 0
        amp = np.abs(res.eta).max(axis=1)
        assert amp.max() < 1.5e-3
        assert amp[-50:].max() < bound_end * 1e-3
        # the output really is held: theta = w(L) / L along the solution (exact to rounding)
        y = [link(3, zeta).output(np.r_[q, np.zeros(4)], "reflected_tip")[0] for q in res.q]
        assert np.abs(y).max() < 1e-12


def test_tip_angle_zero_dynamics_diverge() -> None:
    # Hold tip_angle = 0 and start on the eigenvector of the right half plane zero +35.323
    # (3 modes) at 1e-4: the modal amplitude reaches 1e-3 after 0.0652 s, a growth rate
    # ln(10) / t = 35.3238 (the linear zero to 1e-3; measured 2e-5), and leaves 0.1 (a 10 cm
    # deflection, far outside the small-deflection model) at 0.156 s: divergence.
    zd = analysis.zero_dynamics(link(3), np.zeros(8), "tip_angle")
    ev, V = np.linalg.eig(zd.linearization())
    k = int(np.argmin(np.abs(ev - 35.323)))
    v = np.real(V[:, k])
    v = v / np.abs(v[: zd.n_eta]).max() * 1e-4

    def reach(level):
        def event(t, z):
            return np.abs(z[: zd.n_eta]).max() - level

        return event

    escape = reach(1e-1)
    escape.terminal = True
    res = zd.simulate(v[: zd.n_eta], v[zd.n_eta :], (0.0, 2.0), events=[reach(1e-3), escape])
    assert res.status == 1  # the terminal event fired: divergence
    t_lin, t_esc = float(res.t_events[0][0]), float(res.t_events[1][0])
    assert abs(np.log(10.0) / t_lin / ev[k].real - 1) < 1e-3
    assert t_esc < 0.2
