"""Linear stable inversion of the tip of docs/design.md's flexible link (issue 16).

Independent truths: a forward simulation of the linear model by matrix exponentials and
Gauss-Legendre quadrature (conftest.simulate_linear), the transmission zeros of
`flexarm.analysis` (Emami-Naeini / Van Dooren reduction, a different algorithm from the
Schur split of the normal form used by the inverse), closed-form exponential rates.
"""

from __future__ import annotations

import numpy as np
import pytest
from tip_support import link, simulate_linear

from flexarm import analysis
from flexarm import inversion as inv
from flexarm.errors import ParameterError

MOVE = inv.RestToRest(0.0, 0.5, 1.0, smoothness=3)


@pytest.fixture(scope="module")
def tip():
    model = link(3)
    A, B, C = inv.linear_system(model, "tip_angle")
    return model, A, B, C, inv.stable_inversion(A, B, C, MOVE, dt=1e-3, accuracy=1e-8)


def test_forward_simulation_reproduces_the_desired_tip_to_1e_8(tip) -> None:
    _, A, B, C, res = tip
    knots = [res.t[0], 0.0, 1.0, res.t[-1]]
    t, x = simulate_linear(A, B, res.input_at, res.x[0], knots, per_piece=200)
    err = np.max(np.abs((x @ C.T)[:, 0] - MOVE(t))) / 0.5
    # Quadrature with 8 nodes over 2.5-5 ms steps (|lambda| h < 1): ~1e-13; rounding of the
    # double integrator over 2 s: ~1e-12. Measured 4e-12.
    assert err < 1e-8, err
    # The window's ends are at rest to the requested accuracy.
    assert res.pre_error <= 1e-8 and res.post_error <= 1e-8
    assert np.max(np.abs(res.y - MOVE(res.t))) == 0.0


def test_pre_actuation_decays_at_the_unstable_tip_zero(tip) -> None:
    model, A, B, C, res = tip
    sys = analysis.linearize(model, np.zeros(model.nx), 0.0, outputs=["tip_angle"])
    z = analysis.transmission_zeros(sys)
    sigma = float(np.min(z.real[z.real > 0]))
    assert 35.0 < sigma < 35.5  # 35.323 with three modes (35.375 converged)
    np.testing.assert_allclose(np.sort_complex(res.zeros), np.sort_complex(z), rtol=1e-8)
    assert res.decay_rate == pytest.approx(sigma, rel=1e-10)
    # Before the motion u_ff = c exp(sigma t) + faster terms (the next unstable zeros are
    # > 150 rad/s, e^-(150-35) 0.15 ~ 3e-8 relative at t = -0.15 s).
    t = np.linspace(-res.t_pre, -0.15, 40)
    slope = np.polyfit(t, np.log(np.abs(res.input_at(t))), 1)[0]
    assert slope == pytest.approx(sigma, rel=1e-6), slope
    # After the motion the post-actuation decays at the stable zero -sigma (undamped: +-).
    # Its tail is computed through T^-1 from states of size 1 (rounding ~1e-16 against
    # values down to 1e-9): measured 2e-5 off over the whole tail.
    t = np.linspace(1.15, 1.0 + res.t_post, 40)
    slope = np.polyfit(t, np.log(np.abs(res.input_at(t))), 1)[0]
    assert slope == pytest.approx(-sigma, rel=1e-4), slope


def test_required_window_follows_the_decay_rate(tip) -> None:
    _, A, B, C, res = tip
    loose = inv.stable_inversion(A, B, C, MOVE, dt=1e-3, accuracy=1e-4)
    # One decade of accuracy costs ln(10) / sigma: 4 decades = 0.2607 s at 35.32 rad/s.
    gap = res.t_pre - loose.t_pre
    assert gap == pytest.approx(np.log(1e4) / res.decay_rate, rel=0.02), gap
    with pytest.raises(ParameterError, match=r"t_pre = 0.1 s is too short for accuracy 1e-08"):
        inv.stable_inversion(A, B, C, MOVE, dt=1e-3, t_pre=0.1, accuracy=1e-8)


def test_causal_inversion_diverges_and_the_stable_one_does_not(tip) -> None:
    _, A, B, C, res = tip
    causal = inv.causal_inversion(A, B, C, MOVE, dt=1e-3, t_end=1.6)
    # Same output, but the internal state grows like exp(s t) for the fastest unstable zero
    # (151.95 +- 70.5j rad/s with three modes): from t = 1.2 to 1.6 s by e^(152 * 0.4).
    late = np.max(np.abs(causal.x[causal.t >= 1.55]))
    early = np.max(np.abs(causal.x[(causal.t >= 1.15) & (causal.t <= 1.2)]))
    fastest = float(np.max(res.zeros.real))
    rate = np.log(late / early) / 0.4
    assert rate == pytest.approx(fastest, rel=0.05), rate
    assert np.max(np.abs(causal.u)) > 1e5 * np.max(np.abs(res.u))


def test_preview_inverse_error_decays_with_the_preview(tip) -> None:
    _, A, B, C, res = tip
    errs = []
    for preview in (0.1, 0.2):
        p = inv.preview_inversion(A, B, C, MOVE, preview=preview, dt=1e-3, t_post=0.3)
        t = p.t[(p.t > 0.2) & (p.t < 0.8)]
        errs.append(np.max(np.abs(p.input_at(t) - res.input_at(t))))
    # The truncated tail is expm(-R_u preview) (...): 0.1 s more preview, e^-3.53 = 0.029.
    assert errs[1] / errs[0] == pytest.approx(np.exp(-res.decay_rate * 0.1), rel=0.1)


def test_bad_input_names_the_problem() -> None:
    model = link(3, 0.01)
    A, B, C = inv.linear_system(model, "tip_angle")
    cubic = inv.RestToRest(0.0, 0.5, 1.0, smoothness=1)
    with pytest.raises(ParameterError, match=r"not smooth enough: its acceleration jumps"):
        inv.stable_inversion(A, B, C, cubic, dt=1e-3)
    alpha_c = analysis.critical_alpha(model, np.zeros(model.nx))
    A, B, C = inv.linear_system(model, f"point:{alpha_c!r}")
    with pytest.raises(ParameterError, match=r"zeros on the imaginary axis.*critical alpha"):
        inv.stable_inversion(A, B, C, MOVE, dt=1e-3)
    with pytest.raises(ParameterError, match=r"dt = 0 is invalid"):
        inv.stable_inversion(A, B, C, MOVE, dt=0)
