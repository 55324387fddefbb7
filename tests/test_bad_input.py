"""Bad input raises a clear error naming the argument; nothing panics or returns NaN silently."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa


@pytest.fixture(scope="module")
def setup(seed_acrobot, seed_lqr):
    return seed_acrobot, fa.controllers.StateFeedback(seed_lqr, x_ref=seed_acrobot.upright())


@pytest.mark.parametrize(
    ("x0", "match"),
    [
        (np.zeros(3), r"x0 must have shape \(4,\)"),
        (np.zeros((2, 5)), r"x0 must have shape"),
        (np.zeros((0, 4)), r"x0 must have shape"),
        (np.array([0.0, np.nan, 0, 0]), r"x0\[0, 1\] = nan is not finite"),
        (np.array([[0.0, 0, np.inf, 0]]), r"x0\[0, 2\] = inf is not finite"),
    ],
)
def test_bad_initial_states(setup, x0, match) -> None:
    model, ctrl = setup
    with pytest.raises(ValueError, match=match):
        fa.rollout(model, ctrl, x0, dt=0.01, steps=10)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        (dict(dt=0.0), ValueError, r"dt = 0.0 is invalid"),
        (dict(dt=-1e-3), ValueError, r"dt = -0.001 is invalid"),
        (dict(dt=float("nan")), ValueError, r"dt = nan is invalid"),
        (dict(dt="0.01"), TypeError, r"dt must be a number"),
        (dict(steps=0), ValueError, r"steps = 0 is invalid"),
        (dict(steps=1.5), TypeError, r"steps must be an integer"),
        (dict(integrator="rk5"), ValueError, r"integrator = 'rk5' is unknown"),
        (dict(threads=0), ValueError, r"threads = 0 is invalid"),
        (dict(control_every=0), ValueError, r"control_every = 0 is invalid"),
        (dict(record_every=-1), ValueError, r"record_every = -1 is invalid"),
        (dict(integrator="dopri5", rtol=-1.0), ValueError, r"rtol = -1.0 is invalid"),
    ],
)
def test_bad_settings(setup, kwargs, exc, match) -> None:
    model, ctrl = setup
    settings = dict(dt=0.01, steps=10) | kwargs
    with pytest.raises(exc, match=match):
        fa.rollout(model, ctrl, model.upright(), **settings)


@pytest.mark.parametrize(
    ("params", "match"),
    [
        (dict(m1=-1.0), r"m1 = -1 is invalid: expected a finite number > 0"),
        (dict(m2=0.0), r"m2 = 0 is invalid"),
        (dict(l1=float("nan")), r"l1 = NaN is invalid"),
        (dict(I2=-0.1), r"I2 = -0.1 is invalid"),
        (dict(b1=-1.0), r"b1 = -1 is invalid"),
        (dict(gravity=(0.0, float("inf"))), r"gravity\[1\] = inf is invalid"),
        (dict(actuated=(False, False)), r"actuated = \[false, false\] is invalid"),
    ],
)
def test_bad_parameters(params, match) -> None:
    with pytest.raises(ValueError, match=match):
        fa.TwoLinkArm(**params)


def test_wrong_parameter_types() -> None:
    with pytest.raises(TypeError, match="m1 must be a number"):
        fa.TwoLinkArm(m1="heavy")
    with pytest.raises(ValueError, match="Acrobot has actuated"):
        fa.Acrobot(actuated=(True, False))


def test_controller_and_model_sizes_must_match(setup) -> None:
    model, _ = setup
    with pytest.raises(
        ValueError,
        match=r"state_feedback\.K = shape \(1, 3\) is invalid: expected the model's \(nu, nx\) = "
        r"\(1, 4\)",
    ):
        fa.rollout(
            model, fa.controllers.StateFeedback(np.ones((1, 3))), model.upright(), dt=0.01, steps=5
        )
    with pytest.raises(ValueError, match=r"open_loop\.u = shape \(1, 5, 2\) is invalid"):
        fa.rollout(
            model, fa.controllers.OpenLoop(np.zeros((5, 2))), model.upright(), dt=0.01, steps=5
        )
    with pytest.raises(ValueError, match=r"K\[0, 1\] = NaN is invalid: expected a finite number"):
        fa.controllers.StateFeedback(np.array([[1.0, np.nan, 0, 0]]))
    with pytest.raises(
        ValueError, match=r"u_min\[0\], u_max\[0\] = 3, 1 is invalid: expected u_min <= u_max"
    ):
        fa.rollout(
            model,
            fa.controllers.StateFeedback(np.ones((1, 4)), u_min=3.0, u_max=1.0),
            model.upright(),
            dt=0.01,
            steps=5,
        )
    with pytest.raises(TypeError, match="controller must be a flexarm controller"):
        fa.rollout(model, 42, model.upright(), dt=0.01, steps=5)


def test_callback_errors_propagate_and_bad_shapes_are_named(setup) -> None:
    model, _ = setup

    def boom(t, x):
        raise RuntimeError("controller exploded")

    with pytest.raises(RuntimeError, match="controller exploded"):
        fa.rollout(model, fa.controllers.Callback(boom), model.upright(), dt=0.01, steps=5)
    with pytest.raises(ValueError, match=r"returned shape \[1, 3\]; expected \(1, 1\)"):
        fa.rollout(
            model,
            fa.controllers.Callback(lambda t, x: np.zeros((1, 3))),
            model.upright(),
            dt=0.01,
            steps=5,
        )


def test_nan_from_a_callback_flags_the_rollout(setup) -> None:
    model, _ = setup
    res = fa.rollout(
        model,
        fa.controllers.Callback(lambda t, x: np.full((2, 1), np.nan)),
        np.zeros((2, 4)),
        dt=0.01,
        steps=5,
    )
    assert (res.status == "non_finite").all() and (res.fail_step == 0).all()
    assert np.isnan(res.x[:, 0:]).all()


def test_mixed_models_in_a_batch_are_rejected(seed_acrobot) -> None:
    with pytest.raises(ValueError, match=r"model\[1\]"):
        fa.rollout(
            [seed_acrobot, fa.TwoLinkArm.seed(actuated=(True, True))],
            fa.controllers.ZeroInput(),
            np.zeros((2, 4)),
            dt=0.01,
            steps=5,
        )
    with pytest.raises(ValueError, match="got 2 models for 3 initial states"):
        fa.rollout(
            [seed_acrobot, seed_acrobot],
            fa.controllers.ZeroInput(),
            np.zeros((3, 4)),
            dt=0.01,
            steps=5,
        )


def test_model_methods_check_shapes(seed_acrobot) -> None:
    with pytest.raises(ValueError, match=r"q must have shape \(2,\)"):
        seed_acrobot.mass_matrix([0.0])
    with pytest.raises(ValueError, match=r"x must have shape \(4,\)"):
        seed_acrobot.energy(np.zeros(5))
    with pytest.raises(ValueError, match='output = "elbow" is invalid: expected joint'):
        seed_acrobot.output(np.zeros(4), "elbow")
    with pytest.raises(ValueError, match=r'"point:2" is invalid: .*alpha a number in \[-1, 1\]'):
        seed_acrobot.output(np.zeros(4), "point:2")


def test_memory_is_checked_up_front(setup) -> None:
    model, ctrl = setup
    with pytest.raises(MemoryError, match="record_every=0 for final states only"):
        fa.rollout(
            model, ctrl, np.zeros((1_000_000, 4)) + model.upright(), dt=0.01, steps=10_000_000
        )


def test_scalar_torque_limit_broadcasts_to_every_input() -> None:
    # Regression: a scalar u_max was turned into a 1-vector and refused for nu = 2.
    model = fa.TwoLinkArm.spong1995(actuated=(True, True))
    for ctrl in (
        fa.controllers.StateFeedback(np.ones((2, 4)), u_max=3.0),
        fa.controllers.Saturated(fa.controllers.StateFeedback(np.ones((2, 4))), u_max=3.0),
    ):
        res = fa.rollout(model, ctrl, np.full(4, 2.0), dt=0.01, steps=5)
        assert res.ok.all() and np.abs(res.u).max() == pytest.approx(3.0)
