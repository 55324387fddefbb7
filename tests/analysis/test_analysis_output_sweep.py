"""Output redefinition on the lumped reference beam: sweep, critical alpha, zero convergence."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from analysis_refmodels import LumpedBeam

from flexarm import analysis


def test_sweep_classifies_the_ends() -> None:
    beam = LumpedBeam(n_seg=6)
    x = np.zeros(beam.nx)
    sweep = analysis.output_point_sweep(beam, x, [-1.0, 0.0, 1.0])
    # Reflected tip and joint: minimum phase (zeros on the imaginary axis, undamped); tip: not.
    assert sweep.non_minimum_phase.tolist() == [False, False, True]
    joint = sweep.zeros[1]
    assert np.abs(joint.real).max() < 1e-8 * np.abs(joint).max()


def pencil_zeros(beam: LumpedBeam, alpha: float) -> np.ndarray:
    """Zeros (rad/s) of `point(alpha)` of the undamped lumped beam by a second route: no
    linearization, no state space. `G(s) = c (M s^2 + K)^{-1} b` vanishes where the
    second-order Rosenbrock pencil `[[K + mu M, b], [c, 0]]` (mu = s^2) is singular: its
    finite generalized eigenvalues, each giving the pair `s = +-sqrt(mu)`."""
    n = beam.nq
    c = beam._c_point(alpha)
    a = np.block([[beam.K, beam.Bq], [c[None, :], np.zeros((1, 1))]])
    e = np.zeros((n + 1, n + 1))
    e[:n, :n] = -beam.M
    mu = scipy.linalg.eigvals(a, e)
    mu = mu[np.isfinite(mu)].astype(complex)
    root = np.sqrt(mu)
    return np.concatenate([root, -root])


def by_position(z: np.ndarray) -> np.ndarray:
    """`z` sorted by real part, then imaginary part (rounded, so that rounding noise does not
    reorder a conjugate pair)."""
    return z[np.lexsort((np.round(z.imag, 6), np.round(z.real, 6)))]


def pencil_critical_alpha(beam: LumpedBeam, xtol: float) -> float:
    """Bisection on "a zero with positive real part beyond 1e-7 of the zeros' scale" (the
    same threshold `critical_alpha` uses) with the zeros of `pencil_zeros`."""

    def nmp(alpha: float) -> bool:
        z = pencil_zeros(beam, alpha)
        return z.real.max() > 1e-7 * max(1.0, np.abs(z).max())

    lo, hi = 0.0, 1.0
    assert not nmp(lo) and nmp(hi)
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if nmp(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def test_critical_alpha_by_bisection() -> None:
    beam = LumpedBeam(n_seg=6)
    x = np.zeros(beam.nx)
    a_c = analysis.critical_alpha(beam, x, xtol=1e-9)
    assert 0.0 < a_c < 1.0
    # Independent: the second-order pencil's zeros (no linearization, no transmission-zero
    # code) cross at the same alpha. Both bisections stop within 1e-9; the crossing is a
    # collision of two imaginary pairs, after which the real parts grow like
    # sqrt(alpha - alpha_c), so both predicates flip within ~1e-12 of the true alpha_c and
    # 1e-8 is ten bisection tolerances.
    a_ref = pencil_critical_alpha(beam, xtol=1e-9)
    print(f"alpha_c: flexarm {a_c!r}, pencil {a_ref!r}")
    assert abs(a_c - a_ref) < 1e-8
    # The zeros themselves agree on either side of the crossing (as sets, sorted by real then
    # imaginary part). Not at alpha = 1: the tip output's relative degree rises there and the
    # pencil reports its extra infinite eigenvalues as huge finite ones.
    for alpha in (0.5, a_c - 1e-3, a_c + 1e-3, 0.9):
        mine = analysis.point_zeros(beam, x, alpha)
        ref = pencil_zeros(beam, alpha)
        assert mine.size == ref.size
        atol = 1e-7 * np.abs(ref).max()
        np.testing.assert_allclose(by_position(mine), by_position(ref), rtol=0, atol=atol)
    below = analysis.point_zeros(beam, x, a_c - 1e-6)
    above = analysis.point_zeros(beam, x, a_c + 1e-6)
    scale = np.abs(below).max()
    assert below.real.max() < 1e-7 * scale < above.real.max()


def test_zero_convergence_reports_converged_joint_zeros() -> None:
    # Joint-output zeros of the lumped beam are the clamped-hub frequencies, which converge as
    # segments are added (20 vs 40 segments agree to ~1 % in the lowest ones).
    result = analysis.zero_convergence(
        lambda n: LumpedBeam(n_seg=n, mass=1.0 / n, k=10.0 * n),
        lambda m: np.zeros(m.nx),
        "joint",
        [10, 20, 40],
        rtol=2e-2,
    )
    assert result.converged.size >= 2
    lowest = np.sort(np.abs(result.converged))[:2]
    assert lowest[0] > 0
    assert result.spurious.size + result.converged.size == result.zeros[-1].size

    # Independent truth: the joint-output zeros of an undamped hub-actuated link are +-j
    # times the natural frequencies of the link with the hub clamped (delete the hub
    # coordinate: eig(K_ff, M_ff)). So the zeros of the 40-segment model must be exactly
    # those (1e-7 relative: eigenvalue rounding of a 40x40 problem), and a zero counts as
    # converged precisely when a clamped frequency of the 20-segment model lies within 2 %.
    def clamped(n: int) -> np.ndarray:
        b = LumpedBeam(n_seg=n, mass=1.0 / n, k=10.0 * n)
        w2 = scipy.linalg.eigvalsh(b.K[1:, 1:], b.M[1:, 1:])
        return np.sqrt(w2)

    w40, w20 = clamped(40), clamped(20)
    last = result.zeros[-1]
    assert np.abs(last.real).max() < 1e-7 * np.abs(last).max()
    np.testing.assert_allclose(np.sort(np.abs(last))[::2], w40, rtol=1e-7)
    for z in result.converged:
        assert np.min(np.abs(abs(z) - w20)) <= 2e-2 * abs(z)
    for z in result.spurious:
        assert np.min(np.abs(abs(z) - w20)) > 2e-2 * abs(z)
