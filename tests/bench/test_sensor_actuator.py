"""The native `SensorActuator` wrapper (issue 15), on every model kind: a quantized
measurement is `round(x / q) * q` exactly, a delay of `d` control periods applies the inner
controller's inputs exactly `d` periods later (zero before), and bad steps or delays are
refused naming the field."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C
from flexarm.errors import ParameterError, ParameterTypeError

MODELS = {
    "acrobot": lambda: fa.Acrobot.spong1995(),
    "flexible_link": lambda: fa.FlexibleLink.classic(modes=2),
    "flexible_chain": lambda: fa.PlanarChain(
        [fa.Link.flexible(0.5, 1.0, 5.0, modes=1, joint_inertia=0.05)] * 2
    ),
}


def starts(model, n: int = 6) -> np.ndarray:
    """`(n, nx)` at rest, the first joint angle spread over +-0.4 rad."""
    x0 = np.zeros((n, model.nx))
    x0[:, 0] = np.random.default_rng(3).uniform(-0.4, 0.4, n)
    return x0


@pytest.mark.parametrize("kind", sorted(MODELS))
def test_a_quantized_measurement_is_round_x_over_q_times_q(kind) -> None:
    model = MODELS[kind]()
    q = 0.01  # rad: a coarse encoder, so that most samples move
    # u_0 = -K (x_q - 0) with K = -e_0: the controller outputs the measured first joint angle
    # itself (a multiplication by 1 and sums with exact zeros: no rounding of its own).
    K = np.zeros((model.nu, model.nx))
    K[0, 0] = -1.0
    law = C.SensorActuator(C.StateFeedback(K, np.zeros(model.nx)), {0: q})
    res = fa.rollout(model, law, starts(model), dt=1e-3, steps=200, record_every=1)
    theta, measured = res.x[:, :-1, 0], res.u[:, :-1, 0]
    ratio = theta / q
    assert not np.any(np.abs(ratio - np.trunc(ratio)) == 0.5)  # no ties: np.round's rule is moot
    np.testing.assert_array_equal(measured, np.round(ratio) * q)
    assert np.any(measured != theta)
    # The exact law reads the state itself.
    exact = fa.rollout(model, C.StateFeedback(K, np.zeros(model.nx)), starts(model), dt=1e-3,
                       steps=200, record_every=1)  # fmt: skip
    np.testing.assert_array_equal(exact.u[:, :-1, 0], exact.x[:, :-1, 0])


@pytest.mark.parametrize("kind", sorted(MODELS))
@pytest.mark.parametrize("delay", [1, 3])
def test_a_delay_of_d_periods_shifts_the_applied_inputs_by_d_periods(kind, delay) -> None:
    model = MODELS[kind]()
    x0 = starts(model, 4)
    every, periods = 5, 40
    rng = np.random.default_rng(7)
    u = rng.uniform(-1.0, 1.0, size=(4, periods, model.nu))
    kw = {"dt": 1e-3, "steps": every * periods, "control_every": every, "record_every": every}
    plain = fa.rollout(model, C.OpenLoop(u), x0, **kw)
    late = fa.rollout(model, C.SensorActuator(C.OpenLoop(u), input_delay=delay), x0, **kw)
    # Record j is taken at the start of control period j: its input is the one held over it.
    np.testing.assert_array_equal(late.u[:, delay:periods], plain.u[:, : periods - delay])
    assert np.all(late.u[:, :delay] == 0.0)
    # The plant sees exactly the shifted input sequence: the same run as shifting it by hand.
    shifted = np.concatenate([np.zeros((4, delay, model.nu)), u[:, : periods - delay]], axis=1)
    by_hand = fa.rollout(model, C.OpenLoop(shifted), x0, **kw)
    np.testing.assert_array_equal(late.x, by_hand.x)
    # Delay 0 and no quantization: the inner controller unchanged, bit for bit.
    same = fa.rollout(model, C.SensorActuator(C.OpenLoop(u)), x0, **kw)
    np.testing.assert_array_equal(same.x, plain.x)
    assert np.isfinite(plain.x).all()


def test_bad_steps_and_delays_name_the_field() -> None:
    model = MODELS["acrobot"]()
    inner = C.ZeroInput()
    with pytest.raises(ParameterTypeError, match="input_delay must be an integer"):
        C.SensorActuator(inner, input_delay=1.5)
    with pytest.raises(ValueError, match="input_delay"):
        C.SensorActuator(inner, input_delay=-1)
    with pytest.raises(ParameterError, match=r"quantization\[1\] = -0.1"):
        C.SensorActuator(inner, {1: -0.1})
    with pytest.raises(ParameterError, match="quantization key 7"):
        fa.rollout(model, C.SensorActuator(inner, {7: 0.1}), np.zeros(4), dt=1e-3, steps=2)
    with pytest.raises(ValueError, match="quantization"):
        bad = C.SensorActuator(inner, [0.1, 0.1])
        fa.rollout(model, bad, np.zeros(4), dt=1e-3, steps=2)
    with pytest.raises(ValueError, match=r"quantization\[2\]"):
        nan = C.SensorActuator(inner, [0.1, 0.1, np.nan, 0.0])
        fa.rollout(model, nan, np.zeros(4), dt=1e-3, steps=2)
