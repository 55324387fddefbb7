"""`fa.lqr` refuses weights and linearizations the Riccati equation has no meaning for, and
returns python-control's `(K, S, E)` with `full=True`."""

from __future__ import annotations

import control
import numpy as np
import pytest

import flexarm as fa
from flexarm.errors import ParameterError

ACRO = fa.Acrobot.spong1995()
TOP = ACRO.upright()


@pytest.mark.parametrize(
    ("Q", "R", "match"),
    [
        (np.diag([1.0, -1.0, 1.0, 1.0]), np.eye(1), r"Q is invalid: .*semidefinite.*-1"),
        (np.eye(4) + np.triu(np.ones((4, 4)), 1), np.eye(1), r"Q is invalid: expected a symm"),
        (np.eye(4), -np.eye(1), r"R is invalid: .*positive definite.*-1"),
        (np.eye(4), np.zeros((1, 1)), r"R is invalid: .*positive definite"),
    ],
)
def test_lqr_refuses_bad_weights(Q: np.ndarray, R: np.ndarray, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        fa.lqr(ACRO, TOP, Q, R)
    with pytest.raises(ValueError):
        fa.lqr(ACRO, TOP, Q, R)


def test_lqr_refuses_an_unstabilisable_model() -> None:
    """A two-link arm in the horizontal plane (no gravity) driven at the shoulder only,
    linearized at rest: `A = [[0, I], [0, 0]]`, `B = [0; M^-1 e1]`, so at `s = 0` the PBH matrix
    `[A, B]` has rank 3 < 4 (the linearization cannot move the elbow independently: an
    uncontrollable mode on the imaginary axis). python-control without slycot would not say
    so; `fa.lqr` refuses it."""
    flat = fa.TwoLinkArm.spong1995(gravity=(0.0, 0.0), actuated=(True, False))
    msg = r"\(A, B\) is invalid: expected a stabilisable.*s = 0"
    with pytest.raises(ParameterError, match=msg):
        fa.lqr(flat, np.zeros(4))


def test_stabilisable_pairs_pass_the_pbh_check() -> None:
    """The check refuses only unstable or marginal modes the input cannot move: the upright
    Acrobot with its input removed is refused, the damped hanging rest without input (every
    mode stable) passes, and so does the upright Acrobot with its motor."""
    from flexarm.linear import check_stabilizable

    a, b = ACRO.linearization(TOP)
    with pytest.raises(ParameterError, match=r"\(A, B\)"):
        check_stabilizable(a, 0.0 * b)
    check_stabilizable(a, b)
    hang = fa.Acrobot.drake()
    a_h, b_h = hang.linearization(hang.hanging())
    check_stabilizable(a_h, 0.0 * b_h)


def test_lqr_full_is_python_control() -> None:
    q, r = np.diag([10.0, 10.0, 1.0, 1.0]), np.eye(1)
    k, s, e = fa.lqr(ACRO, TOP, q, r, full=True)
    a, b = ACRO.linearization(TOP)
    k_ref, s_ref, e_ref = control.lqr(a, b, q, r)
    np.testing.assert_array_equal(k, k_ref)
    np.testing.assert_array_equal(s, s_ref)
    np.testing.assert_array_equal(np.sort_complex(e), np.sort_complex(np.ravel(e_ref)))
    np.testing.assert_array_equal(fa.lqr(ACRO, TOP, q, r), k)
    # S solves the Riccati equation and E are the eigenvalues of A - B K.
    res = a.T @ s + s @ a - s @ b @ np.linalg.solve(r, b.T) @ s + q
    assert np.abs(res).max() < 1e-9 * np.abs(s).max()
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a - b @ k)), np.sort_complex(e),
                               rtol=1e-9)  # fmt: skip
    assert (e.real < 0).all()


def test_lqr_accepts_semidefinite_q() -> None:
    """`Q = diag(1, 1, 0, 0)` is positive semidefinite: accepted (the pair is detectable)."""
    k = fa.lqr(ACRO, TOP, np.diag([1.0, 1.0, 0.0, 0.0]), 1.0)
    assert np.isfinite(k).all()


def test_lqr_takes_a_state_space_as_python_control_does() -> None:
    """`fa.lqr(sys, Q, R)` on a python-control `StateSpace` is python-control's call with
    flexarm's checks: the gain of the model's own linearization bit for bit (the same
    `(A, B)`), positional or keyword weights, `full=True` as `control.lqr` returns it."""
    a, b = ACRO.linearization(TOP)
    sys = control.ss(a, b, np.eye(4), np.zeros((4, 1)))
    q, r = np.diag([1.0, 2.0, 3.0, 4.0]), np.array([[0.5]])
    k_model = fa.lqr(ACRO, TOP, q, r)
    assert np.array_equal(fa.lqr(sys, q, r), k_model)
    assert np.array_equal(fa.lqr(sys, Q=q, R=r), k_model)
    k, s, e = fa.lqr(sys, q, r, full=True)
    k_ref, s_ref, e_ref = control.lqr(sys, q, r)
    assert np.array_equal(k, k_ref) and np.array_equal(s, s_ref)
    assert np.array_equal(e, np.asarray(e_ref).reshape(-1))
    assert np.array_equal(fa.lqr(sys), control.lqr(sys, np.eye(4), np.eye(1))[0])
    with pytest.raises(ParameterError, match=r"Q is invalid: .*semidefinite"):
        fa.lqr(sys, np.diag([1.0, -1.0, 1.0, 1.0]), r)
    with pytest.raises(ParameterError, match=r"sys is invalid: .*continuous-time.*dt = 0.01"):
        fa.lqr(control.ss(a, b, np.eye(4), np.zeros((4, 1)), dt=0.01), q, r)
    with pytest.raises(TypeError, match="u_eq"):
        fa.lqr(sys, q, r, u_eq=[0.0])
    with pytest.raises(TypeError, match="x_eq"):
        fa.lqr(ACRO)
