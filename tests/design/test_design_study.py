"""Design study: parametrization, exact gradients, and the constrained shape optimization."""

import importlib.util
import pathlib

import numpy as np
import pytest
from design_reference import fd_clamped, transfer_frequencies

from flexarm.design import LinkDesign, optimize_shape

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def design():
    return LinkDesign()


@pytest.fixture(scope="module")
def opt_hub(design):
    return optimize_shape(design, "hub_pinned")


def test_defaults_and_linear_functionals(design):
    t = design.uniform()
    # 2700 kg/m^3 * 0.05 m * 0.005 m = 0.675 kg/m over 1 m; inertia rho L^3 / 3 = 0.225.
    assert design.mass(t) == pytest.approx(0.675, rel=1e-14)
    assert design.link_inertia(t) == pytest.approx(0.225, rel=1e-14)
    assert design.total_inertia(t) == pytest.approx(0.05 + 0.225 + 0.1, rel=1e-14)
    assert design.uniform_for_total_inertia(0.375) == pytest.approx(5e-3, rel=1e-13)
    x = np.linspace(0, 1, 11)
    tt = np.array([8, 6, 5, 4, 3]) * 1e-3
    np.testing.assert_allclose(
        design.thickness(tt, x), np.interp(x, design.control_points, tt), rtol=1e-15
    )


@pytest.mark.parametrize("profile,n", [("linear", 5), ("stepped", 4), ("bernstein", 4)])
@pytest.mark.parametrize("kind", ["hub_pinned", "clamped"])
def test_frequency_gradient_matches_finite_differences(profile, n, kind):
    # Exact eigenvalue sensitivity vs central differences (step 1e-7 m on ~5 mm, truncation
    # ~1e-10, rounding ~1e-8 relative). Measured agreement 1e-10 .. 2e-8; 1e-6 asserted.
    d = LinkDesign(profile=profile, n_control=n)
    t = np.linspace(7e-3, 3e-3, n)
    _, g = d.first_frequency(t, kind)
    h = 1e-7
    fd = np.array(
        [
            (d.first_frequency(t + h * e, kind)[0] - d.first_frequency(t - h * e, kind)[0])
            / (2 * h)
            for e in np.eye(n)
        ]
    )
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


def test_optimum_keeps_inertia_and_beats_uniform(design, opt_hub):
    r = opt_hub
    # Equality constraint: the brief asks 1e-6 relative; it is linear in t, so SLSQP meets it
    # to rounding (measured 0).
    assert r.inertia_error < 1e-6
    assert abs(r.optimum.total_inertia / r.target_inertia - 1) < 1e-12
    assert r.uniform.total_inertia == pytest.approx(r.target_inertia, rel=1e-13)
    # Beats the uniform link of equal inertia: 51.228 -> 124.811 rad/s (+143.6 %), the numbers
    # reported in the flexarm.design docstring (1e-3 absolute on the gain). 51.2276 is exact
    # theory, not only a pin: the uniform link is one segment for the transfer-matrix solution
    # (design_reference, exact for piecewise-uniform beams), which the 120-element mesh
    # matches to its h^4 error (measured ~1e-9; 1e-7 asserted, as in the stepped test).
    # 124.811 and 1.4364 are regression pins of SLSQP's optimum (measured when the test was
    # written, 6 and 5 digits): the optimum is checked independently by a second algorithm
    # (test_trust_constr_agrees), by optimality under feasible perturbations
    # (test_optimum_is_a_constrained_local_maximum), by a 400-element mesh and a
    # finite-difference solver (test_optimum_frequency_confirmed_independently) and, for the
    # exactly solvable stepped profile, by transfer matrices (slow test below).
    t_u = r.uniform_thickness
    dens, e, width = design.material.density, design.material.youngs_modulus, design.width
    exact_uniform = transfer_frequencies(
        [(design.length, dens * width * t_u, e * width * t_u**3 / 12)],
        1,
        hub_inertia=design.hub_inertia,
        tip_mass=design.payload_mass,
    )[0]
    assert r.uniform_first_frequency == pytest.approx(exact_uniform, rel=1e-7)
    assert r.uniform_first_frequency == pytest.approx(51.2276, rel=1e-5)
    assert r.first_frequency == pytest.approx(124.811, rel=1e-4)
    assert r.gain == pytest.approx(1.4364, abs=1e-3)
    # The optimum moves material to the joint: root at the 15 mm bound, tip at 1 mm.
    assert r.thickness[0] == pytest.approx(15e-3, rel=1e-9)
    assert r.thickness[-1] == pytest.approx(1e-3, rel=1e-9)
    assert np.all(np.diff(r.thickness) < 0)


def test_optimum_is_a_constrained_local_maximum(design, opt_hub):
    # Perturb along feasible directions: keep a . dt = 0 (inertia) and the active bounds (first
    # and last control points), and move the interior thicknesses. The frequency must not rise.
    t = opt_hub.thickness
    a = design.inertia_coefficients()
    f0 = design.first_frequency(t)[0]
    rng = np.random.default_rng(0)
    for _ in range(10):
        dt = np.zeros(t.size)
        dt[1:-1] = rng.normal(size=t.size - 2)
        dt[1:-1] -= (a[1:-1] @ dt[1:-1]) / (a[1:-1] @ a[1:-1]) * a[1:-1]
        dt *= 2e-5 / np.linalg.norm(dt)
        assert design.first_frequency(t + dt)[0] <= f0 * (1 + 1e-12)


def test_trust_constr_agrees(design, opt_hub):
    # A second algorithm reaches the same optimum (measured 4e-7 relative in thickness).
    r = optimize_shape(design, "hub_pinned", method="trust-constr")
    assert r.inertia_error < 1e-6
    np.testing.assert_allclose(r.thickness, opt_hub.thickness, rtol=1e-5)
    assert r.first_frequency == pytest.approx(opt_hub.first_frequency, rel=1e-8)


def test_mass_cap_and_clamped_objective(design):
    capped = optimize_shape(design, "hub_pinned", max_mass=0.675)
    assert capped.optimum.mass <= 0.675 * (1 + 1e-9)
    assert capped.inertia_error < 1e-6
    # Fixed inertia AND fixed mass leave little freedom: +2.0 % (measured 0.0204; a
    # regression pin of SLSQP's optimum, 1e-3 absolute on the gain).
    assert capped.gain == pytest.approx(0.0204, abs=1e-3)
    clamped = optimize_shape(design, "clamped")
    assert clamped.inertia_error < 1e-6
    # Clamped-with-payload objective: 20.432 -> 76.300 rad/s (+273.4 %; regression pin of
    # the optimum, 2e-3 on the gain). The uniform end is exact theory: one segment for the
    # transfer-matrix solution, clamped with the payload (1e-7, the mesh's h^4 error).
    t_u = clamped.uniform_thickness
    dens, e, width = design.material.density, design.material.youngs_modulus, design.width
    exact = transfer_frequencies(
        [(design.length, dens * width * t_u, e * width * t_u**3 / 12)],
        1,
        tip_mass=design.payload_mass,
    )[0]
    assert clamped.uniform_first_frequency == pytest.approx(exact, rel=1e-7)
    assert clamped.gain == pytest.approx(2.7343, abs=2e-3)


def test_optimum_frequency_confirmed_independently(design, opt_hub):
    # The reported clamped frequency of the optimal (piecewise-linear) link by the independent
    # finite-difference solver with the payload as tip mass (1e-5 asserted), and the 120-element
    # study mesh against 400 elements: measured 6e-7 (h^4 error of the steep 15 -> 1 mm taper),
    # 2e-6 asserted.
    link = design.link(opt_hub.thickness)
    fd, _ = fd_clamped(1.0, link.rho, link.ei, 400, 1, tip_mass=design.payload_mass)
    assert opt_hub.optimum.clamped_frequencies[0] == pytest.approx(fd[0], rel=1e-5)
    fine = design.evaluate(opt_hub.thickness, n_elements=400)
    np.testing.assert_allclose(
        opt_hub.optimum.hub_pinned_frequencies, fine.hub_pinned_frequencies, rtol=2e-6
    )


@pytest.mark.slow
def test_stepped_design_verified_by_transfer_matrix():
    # A stepped (piecewise-constant) design is exactly solvable: its optimal hub-pinned first
    # frequency and the uniform reference are confirmed by the transfer-matrix solution, so the
    # reported gain (+114 %) is not a discretization artefact. Measured 4e-10; 1e-7 asserted.
    d = LinkDesign(profile="stepped", n_control=5)
    r = optimize_shape(d, "hub_pinned")
    assert r.inertia_error < 1e-6 and r.gain > 1.0
    seg = d.length / d.n_control
    b, dens, e = d.width, d.material.density, d.material.youngs_modulus

    def exact(t):
        segs = [(seg, dens * b * tk, e * b * tk**3 / 12) for tk in t]
        return transfer_frequencies(segs, 1, hub_inertia=d.hub_inertia, tip_mass=d.payload_mass)[0]

    f_opt = exact(r.thickness)
    f_uni = exact(np.full(d.n_control, r.uniform_thickness))
    assert r.first_frequency == pytest.approx(f_opt, rel=1e-7)
    assert r.uniform_first_frequency == pytest.approx(f_uni, rel=1e-7)
    assert f_opt / f_uni - 1 == pytest.approx(r.gain, abs=1e-6)


def test_modal_data_of_a_design(design, opt_hub):
    md = design.modal_data(opt_hub.thickness, 3)
    assert md.mass == pytest.approx(opt_hub.optimum.mass, rel=1e-12)
    assert md.inertia == pytest.approx(opt_hub.optimum.link_inertia, rel=1e-12)
    # ModalData uses 200 elements, the study 120: the h^4 difference (measured 6e-7) -> 2e-6.
    np.testing.assert_allclose(md.frequencies, opt_hub.optimum.clamped_frequencies, rtol=2e-6)


def test_bernstein_profile():
    # Bernstein basis: non-negative partition of unity, so control bounds bound t(x).
    d = LinkDesign(profile="bernstein", n_control=4)
    x = np.linspace(0, 1, 101)
    b = d.basis(x)
    assert np.all(b >= 0)
    np.testing.assert_allclose(b.sum(axis=0), 1.0, rtol=1e-14)
    # A quadratic (3 parameters) already gives almost the 5-point piecewise-linear gain:
    # measured +143.05 % vs +143.64 % (a regression pin of SLSQP's optimum, 1e-3 on the gain;
    # the optimizer and the mesh are checked independently by the tests above).
    d3 = LinkDesign(profile="bernstein", n_control=3)
    r = optimize_shape(d3)
    assert r.inertia_error < 1e-6
    assert r.gain == pytest.approx(1.4305, abs=1e-3)
    assert np.min(d3.thickness(r.thickness, x)) >= 1e-3 * (1 - 1e-12)


@pytest.mark.slow
def test_example_script_writes_png(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "link_design", ROOT / "examples" / "link_design.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "study.png"
    study = mod.main([str(out)])
    assert out.stat().st_size > 50_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert study["free"].gain == pytest.approx(1.4364, abs=1e-3)
    d = mod.modal_data_for_rust(study)
    assert isinstance(d["modal_mass"], np.ndarray) and d["modal_mass"].shape == (4, 4)
