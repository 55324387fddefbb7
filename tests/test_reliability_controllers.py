"""Reliability of the controller library (issue 6, extended): every controller kind against a
model of the wrong size, wrong types, determinism of the stateful laws (observer noise,
swing-up switching) across thread counts and runs, and a bounded fuzz of every controller
constructor in `fa.controllers`.

Only `ValueError` / `TypeError` naming the argument may come out of a constructor or of
`build` (sizes can only be checked against a model); a controller that was accepted and built
rolls out 20 steps without raising (statuses may flag trouble), never a panic
(`flexarm.InternalError`) or a hang.
"""

from __future__ import annotations

import math
from datetime import timedelta

import numpy as np
import pytest
from helpers import assert_fuzz_accepted, assert_status_matches_records
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexarm as fa

C = fa.controllers
R = fa.references
FUZZ = settings(
    max_examples=200,
    deadline=timedelta(seconds=20),
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


def link3() -> fa.FlexibleLink:
    return fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, modes=3)


ACRO = fa.Acrobot.spong1995()
LINK = link3()  # nq = 4, nx = 8, nu = 1
CHAIN = fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 20.0, modes=2), fa.Link.rigid(0.5, 0.6)])
ARM = fa.FlexibleJointArm.single_link(mass=1.0, length=1.0, motor_inertia=0.1, stiffness=50.0)


def roll(model, ctrl, steps=5, **kw):
    return fa.rollout(model, ctrl, np.zeros(model.nx), dt=1e-3, steps=steps, **kw)


# ---------------------------------------------------------------------------------------------
# Every controller kind against a model of the wrong size. (ZeroInput takes its sizes from the
# model and Callback is checked on its first output.)

A4, B4, C4 = np.eye(4), np.ones((4, 1)), np.eye(1, 4)
MISMATCHES = [
    ("OpenLoop", LINK, lambda: C.OpenLoop(np.zeros((5, 2))),
     r"open_loop\.u = shape \(1, 5, 2\) is invalid: expected the model's \(N, T, nu\) = "
     r"\(N, T, 1\)"),
    ("StateFeedback", LINK, lambda: C.StateFeedback(np.ones((1, 4))),
     r"state_feedback\.K = shape \(1, 4\) is invalid: expected the model's \(nu, nx\) = "
     r"\(1, 8\)"),
    ("StateFeedback.x_ref", LINK, lambda: C.StateFeedback(np.ones((1, 8)), x_ref=np.zeros(4)),
     r"state_feedback\.x_ref = shape \(4,\) is invalid: expected \(nx,\) with nx = 8, the "
     r"size K gives"),
    ("Callback", LINK, lambda: C.Callback(lambda t, x: np.zeros((1, 2))),
     r"returned shape \[1, 2\]; expected \(1, 1\)"),
    ("JointPD", LINK, lambda: C.JointPD([0.0, 0.0], 1.0, 1.0),
     r"reference = length 2 is invalid: expected one joint per input \(1 values\)"),
    ("JointPD.kp", LINK, lambda: C.JointPD(0.0, [1.0, 2.0], 1.0),
     r"kp = shape \(2,\) is invalid: expected a number or shape \(1,\)"),
    ("JointPDStrainFeedback", ACRO, lambda: C.JointPDStrainFeedback(1.0, 1.0, 1.0),
     r"model = n_joints = 2, nu = 1, nq = 2 is invalid: expected a single actuated flexible "
     r"link"),
    ("ComputedTorque", LINK, lambda: C.ComputedTorque([0.0, 0.0], 1.0, 1.0),
     r"reference = length 2 is invalid: expected one joint per model joint \(1 values\)"),
    ("ComputedTorque.underactuated", ACRO, lambda: C.ComputedTorque([0.0, 0.0], 1.0, 1.0),
     r"model = 1 of 2 joints actuated is invalid: expected every joint actuated"),
    ("CollocatedPFL", LINK, lambda: C.CollocatedPFL([0.0, 0.0], 1.0, 1.0),
     r"reference = length 2 is invalid: expected one entry per linearized coordinate "
     r"\(1 values\)"),
    # (On LINK, 3 passive coordinates for 1 input, Rust names the model first: the row below.)
    ("NonCollocatedPFL", ACRO, lambda: C.NonCollocatedPFL([0.0, 0.0], 1.0, 1.0),
     r"reference = length 2 is invalid: expected one entry per linearized coordinate "
     r"\(1 values\)"),
    ("NonCollocatedPFL.square", LINK, lambda: C.NonCollocatedPFL([0.0] * 3, 1.0, 1.0),
     r"model = 3 passive coordinates, 1 inputs is invalid: expected as many passive"),
    ("EnergySwingUp", LINK, lambda: C.EnergySwingUp(),
     r"model = nq = 4, nu = 1 is invalid: expected a two-coordinate arm"),
    ("swing_up_and_balance", LINK, lambda: C.swing_up_and_balance(LINK),
     r"swing_up_and_balance needs a two-coordinate arm .* nq = 4, nu = 1"),
    ("Saturated.inner", LINK, lambda: C.Saturated(C.StateFeedback(np.ones((1, 4))), 1.0),
     r"state_feedback\.K = shape \(1, 4\) is invalid: expected the model's \(nu, nx\) = "
     r"\(1, 8\)"),
    ("Saturated.u_max", LINK, lambda: C.Saturated(C.ZeroInput(), [1.0, 2.0]),
     r"u_max = shape \(2,\) is invalid: expected a number or shape \(1,\)"),
    ("Switching.ball", LINK, lambda: C.Switching(C.ZeroInput(), C.ZeroInput(),
                                                  C.ball(np.zeros(4), 1.0)),
     r"center = length 4 is invalid: expected the model's shape \(nx,\) \(8 values\)"),
    ("Switching.quadratic", LINK, lambda: C.Switching(C.ZeroInput(), C.ZeroInput(),
                                                       C.quadratic(np.zeros(8), np.eye(4), 1.0)),
     r"P = length 16 is invalid: expected shape \(8, 8\) \(64 values\)"),
    ("SeedBackstepping", LINK, lambda: C.SeedBackstepping(),
     r"model = nq = 4, actuated coordinates \[0\] is invalid: expected an Acrobot"),
    ("FlexibleJointBackstepping", LINK, lambda: C.FlexibleJointBackstepping(1, 1, 1, 1),
     r"flexible_joint_backstepping\.model = a FlexibleLink with nx = 8, nu = 1 is invalid: "
     r"expected a single-link FlexibleJointArm"),
    # Found by this file: sizes match (nx = 4, nu = 1), but the state of an Acrobot is not
    # [link, motor, rates]; it used to be accepted.
    ("FlexibleJointBackstepping.kind", ACRO, lambda: C.FlexibleJointBackstepping(1, 1, 1, 1),
     r"flexible_joint_backstepping\.model = a TwoLinkArm with nx = 4, nu = 1 is invalid"),
    ("LuenbergerObserver.C_meas", LINK,
     lambda: C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=1e-3),
     r"luenberger_observer\.C_meas = shape \(1, 4\) is invalid: expected the model's "
     r"\(ny, nx\) = \(ny, 8\)"),
    ("LuenbergerObserver.B", LINK,
     lambda: C.LuenbergerObserver(A4, np.ones((4, 2)), C4, np.ones(4), np.ones((2, 4)),
                                  period=1e-3, C_meas=np.eye(1, 8)),
     r"luenberger_observer\.B = shape \(4, 2\) is invalid: expected the model's \(n, nu\) = "
     r"\(n, 1\)"),
    ("LuenbergerObserver.x_op", LINK,
     lambda: C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=1e-3,
                                  C_meas=np.eye(1, 8), x_op=np.zeros(4)),
     r"luenberger_observer\.x_op = shape \(4,\) is invalid: expected the model's \(nx,\) = "
     r"\(8,\)"),
    # Found by this file: an observer discretized over 5 ms ran silently at a 1 ms control
    # period (integrating the wrong interval); the period is now checked against the rollout.
    ("LuenbergerObserver.period", LINK,
     lambda: C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=5e-3,
                                  C_meas=np.eye(1, 8)),
     r"period = 0.005 is invalid: .* control_every \* dt = 0.001"),
    ("TrajectoryTracking", LINK,
     lambda: C.TrajectoryTracking(0.0, 1e-3, np.zeros((3, 4)), np.zeros(3), np.ones((1, 4))),
     r"trajectory_tracking\.x_d = shape \(3, 4\) is invalid: expected the model's "
     r"\(n_samples, nx\) = \(n_samples, 8\)"),
    ("LQI", LINK, lambda: C.LQI(np.ones((1, 4)), np.ones((1, 1)), np.ones((1, 8)), [0.0]),
     r"lqi\.C = shape \(1, 8\) is invalid: expected \(ny, nx\) with nx = 4, the size K gives"),
    ("OutputLinearization", LINK, lambda: C.OutputLinearization(np.ones((1, 3)), 0.0, 1.0, 1.0),
     r"output_linearization\.C = shape \(1, 3\) is invalid: expected the model's \(nu, nq\) = "
     r"\(1, 4\)"),
    ("Disturbed", LINK, lambda: C.Disturbed(C.ZeroInput(), [C.Step(0.0, 1.0, index=1)]),
     r"disturbance 0 index = 1 is invalid: expected an input index < nu = 1"),
    ("PID", LINK, lambda: C.PID(np.ones((1, 4)), 0.0, kp=1.0),
     r"pid\.C = shape \(1, 4\) is invalid: expected the model's \(nu, nx\) = \(1, 8\)"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "model", "make", "match"), MISMATCHES, ids=[m[0] for m in MISMATCHES]
)
def test_every_controller_kind_rejects_a_model_of_the_wrong_size(name, model, make, match) -> None:
    with pytest.raises(ValueError, match=match):
        roll(model, make())


def test_the_observer_period_may_be_a_multiple_of_dt() -> None:
    obs = C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=5e-3,
                               C_meas=np.eye(1, 8))  # fmt: skip
    assert roll(LINK, obs, steps=20, control_every=5).ok.all()
    with pytest.raises(ValueError, match="period = 0.005 is invalid"):
        roll(LINK, C.Saturated(obs, 1.0), control_every=4)


def test_every_controller_kind_builds_for_a_model_of_the_right_size() -> None:
    # The counterpart of the table above: the same kinds on a model that fits.
    kinds = [
        (LINK, C.ZeroInput()), (LINK, C.OpenLoop(np.zeros((5, 1)))),
        (LINK, C.StateFeedback(np.ones((1, 8)))), (LINK, C.JointPD(0.0, 1.0, 1.0)),
        (LINK, C.JointPDStrainFeedback(1.0, 1.0, 1.0, 0.1, 0.1)),
        (LINK, C.ComputedTorque(0.0, 1.0, 1.0)), (LINK, C.CollocatedPFL(0.0, 1.0, 1.0)),
        (ACRO, C.NonCollocatedPFL(math.pi, 1.0, 1.0)), (ACRO, C.EnergySwingUp()),
        (ACRO, C.swing_up_and_balance(ACRO)), (LINK, C.Saturated(C.ZeroInput(), 1.0)),
        (LINK, C.Switching(C.ZeroInput(), C.JointPD(0.0, 1.0, 1.0), C.ball(np.zeros(8), 1.0))),
        (ACRO, C.SeedBackstepping()), (ARM, C.FlexibleJointBackstepping.from_model(ARM)),
        (LINK, C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=1e-3,
                                    C_meas=np.eye(1, 8))),
        (CHAIN, C.JointPD([0.0, 0.0], 1.0, 1.0)),
        (LINK, C.TrajectoryTracking(0.0, 1e-3, np.zeros((3, 8)), np.zeros(3), np.ones((1, 8)))),
        (LINK, C.LQI(np.ones((1, 8)), np.ones((1, 1)), np.ones((1, 8)), [0.0])),
        (LINK, C.OutputLinearization("point:0.5", 0.0, 1.0, 1.0)),
        (LINK, C.Disturbed(C.ZeroInput(), [C.Noise(0.1, 10.0),
                                           C.Step(0.0, 1.0, 3, "measurement")])),
        (LINK, C.PID(np.eye(1, 8), 0.0, kp=1.0, ki=1.0, kd=1.0, tf=0.01)),
        (LINK, C.PID.on_joints(LINK, 0.5, kp=1.0, ki=1.0, kd=1.0)),
    ]  # fmt: skip
    for model, ctrl in kinds:
        res = roll(model, ctrl)
        assert res.status[0] in fa.STATUS_NAMES
        assert_status_matches_records(res, 5)


@pytest.mark.parametrize(
    ("make", "exc", "match"),
    [
        (lambda: C.OpenLoop("abc"), TypeError, "u must be an array of numbers, got str"),
        (lambda: C.StateFeedback({"a": 1}), TypeError, "K must be an array of numbers"),
        (lambda: C.StateFeedback(np.ones((1, 4)), x_ref="x"), TypeError, "x_ref must be"),
        (lambda: C.Callback(3), TypeError, "Callback needs a callable, got int"),
        # Found by this file: None became the set point NaN ("q[0] = NaN is invalid") and
        # ZVShaper("fast") raised float()'s message; both now name the argument.
        (lambda: C.JointPD(None, 1.0, 1.0), TypeError, "reference must be a Reference"),
        (lambda: C.JointPD([0.0, math.nan], 1.0, 1.0), ValueError,
         r"reference\[1\] = nan is not finite"),
        (lambda: C.JointPDStrainFeedback("up", 1.0, 1.0), TypeError,
         "setpoint must be a number, got str"),
        (lambda: C.NonCollocatedPFL(0.0, 1.0, 1.0, singular="skip"), ValueError,
         "singular = 'skip' is invalid"),
        (lambda: C.NonCollocatedPFL(0.0, 1.0, 1.0, det_min="0"), TypeError, "det_min"),
        (lambda: C.EnergySwingUp(k1="20"), TypeError, "k1 must be a number, got str"),
        (lambda: C.EnergySwingUp(q_top="up"), TypeError, "q_top must be an array of numbers"),
        (lambda: C.Saturated(lambda t, x: 0.0, 1.0), TypeError, "inner must be a flexarm"),
        (lambda: C.Switching(C.ZeroInput(), 3, C.ball(np.zeros(4), 1.0)), TypeError,
         "second must be a flexarm controller, got int"),
        (lambda: C.Switching(C.ZeroInput(), C.ZeroInput(), "near"), TypeError,
         "condition must be a SwitchCondition"),
        (lambda: C.ball("c", 1.0), TypeError, "center must be an array of numbers"),
        (lambda: C.quadratic(np.zeros(8), None, 1.0), TypeError,
         r"P must be an \(nx, nx\) array for a quadratic region, got None"),
        (lambda: C.SeedBackstepping(k1=None), TypeError, "k1 must be a number, got NoneType"),
        (lambda: C.FlexibleJointBackstepping(1, 1, "stiff", 1), TypeError,
         "stiffness must be a number, got str"),
        (lambda: C.FlexibleJointBackstepping(1, 1, 1, 1, gains=[1, 2]), ValueError,
         r"gains = 2 entries is invalid: expected 4 entries"),
        (lambda: C.LuenbergerObserver("A", B4, C4, np.ones(4), np.ones((1, 4)), period=1e-3),
         TypeError, "A must be an array of numbers"),
        (lambda: C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period="1ms"),
         TypeError, "period must be a number, got str"),
        (lambda: C.LuenbergerObserver(A4, B4, C4, np.ones(4), np.ones((1, 4)), period=1e-3,
                                      seed=-1), ValueError, "seed = -1 is invalid"),
        (lambda: C.ZVShaper("fast"), TypeError, "omega_n must be a number, got str"),
        (lambda: C.ZVDShaper(10.0, None), TypeError, "zeta must be a number, got NoneType"),
        (lambda: C.TrajectoryTracking(0.0, 1e-3, "x", np.zeros(3), np.ones((1, 8))), TypeError,
         "x_d must be an array of numbers"),
        (lambda: C.LQI("K", 1.0, 1.0, [0.0]), TypeError, "K must be an array of numbers"),
        (lambda: C.LQI(np.ones((1, 8)), 1.0, 1.0, [0.0], anti_windup="soft"), ValueError,
         "anti_windup = 'soft' is invalid"),
        (lambda: C.Disturbed(3, []), TypeError, "inner must be a flexarm controller, got int"),
        (lambda: C.Disturbed(C.ZeroInput(), [1.0]), TypeError,
         "disturbances must be Step, Pulse or Noise, got float"),
        (lambda: C.OutputLinearization("tip_angle", None, 1.0, 1.0), TypeError,
         "reference must be a Reference"),
        (lambda: C.PID("C", 0.0), TypeError, "C must be an array of numbers"),
        (lambda: C.PID(np.eye(1, 8), 0.0, anti_windup="soft"), ValueError,
         "anti_windup = 'soft' is invalid"),
    ],
)  # fmt: skip
def test_wrong_types_name_the_argument(make, exc, match) -> None:
    with pytest.raises(exc, match=match):
        make()


def test_fuzz_regressions() -> None:
    # Inputs the fuzz below found; each used to end in an undocumented exception (a
    # RuntimeWarning turned error, an AssertionError) or in a message without the argument.
    with pytest.raises(ValueError, match=r"Q\[0, 0\] = inf is not finite"):
        C.swing_up_and_balance(ACRO, Q=[math.inf, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"R must be a number or have shape \(1, 1\)"):
        C.swing_up_and_balance(ACRO, R=np.eye(2))
    with pytest.raises(ValueError, match=r"kp, kd, ks, ksd = 1.0, 1.0, 1.5e308, 0.0 is invalid"):
        roll(LINK, C.JointPDStrainFeedback(0.5, 1.0, 1.0, ks=1.5e308))
    with pytest.raises(ValueError, match="kp = inf is invalid: expected a finite number"):
        C.JointPDStrainFeedback(0.5, math.inf, 1.0)
    with pytest.raises(TypeError, match="P must be an"):
        C.Switching(C.ZeroInput(), C.ZeroInput(), C.quadratic(np.zeros(8), None, 1.0))


# ---------------------------------------------------------------------------------------------
# Determinism of the stateful library controllers: thread counts 1 and 2, repeated runs.


def observer_case():
    # A 3-mode flexible link under LQR on a Kalman observer of its full model, measuring the
    # hub and tip angles with noise: the noise is a pure function of (seed, rollout, step).
    sys = fa.linearize(LINK, np.zeros(8), outputs=["joint", "tip_angle"])
    k = fa.lqr(LINK, np.zeros(8), Q=np.eye(8), R=np.eye(1))
    obs = C.LuenbergerObserver.from_statespace(
        sys, LINK, k, QN=np.eye(8), RN=1e-4 * np.eye(2), period=1e-3, x_op=np.zeros(8),
        noise_std=[1e-3, 2e-3], seed=7,
    )  # fmt: skip
    x0 = np.random.default_rng(2).uniform(-0.05, 0.05, (64, 8))
    return LINK, obs, x0, dict(dt=1e-3, steps=1000, record_every=10)


def swing_up_case():
    x0 = np.random.default_rng(3).uniform(-0.1, 0.1, (64, 4))
    return ACRO, C.swing_up_and_balance(ACRO), x0, dict(dt=2e-3, steps=5000, record_every=50)


@pytest.mark.parametrize("case", [observer_case, swing_up_case], ids=["observer", "swing_up"])
def test_stateful_controllers_are_bit_identical_across_threads_and_runs(case) -> None:
    model, ctrl, x0, run = case()
    runs = [fa.rollout(model, ctrl, x0, threads=t, **run) for t in (1, 2, 2, 1)]
    for other in runs[1:]:
        assert other.x.tobytes() == runs[0].x.tobytes()
        assert other.u.tobytes() == runs[0].u.tobytes()
        assert other.status.tolist() == runs[0].status.tolist()
    assert runs[0].ok.all()


def test_observer_noise_depends_on_the_seed_only() -> None:
    model, obs, x0, run = observer_case()
    a = fa.rollout(model, obs, x0, **run)
    # A rollout's noise does not depend on its neighbours: rollout 5 alone, as rollout 0 of a
    # batch of one, sees different noise (the rollout index is part of the stream) ...
    alone = fa.rollout(model, obs, x0[5], **run)
    assert alone.u.tobytes() != a.u[5:6].tobytes()
    # ... while the same batch prefix gives the same bits, and another seed other bits.
    prefix = fa.rollout(model, obs, x0[:10], **run)
    assert prefix.u.tobytes() == a.u[:10].tobytes()
    other = C.LuenbergerObserver(
        obs.A, obs.B, obs.C, obs.L, obs.K, period=obs.period, C_meas=obs.C_meas,
        x_op=obs.x_op, noise_std=obs.noise_std, seed=8,
    )  # fmt: skip
    assert fa.rollout(model, other, x0, **run).u.tobytes() != a.u.tobytes()


# ---------------------------------------------------------------------------------------------
# Fuzzing every controller constructor in fa.controllers with wild values.

wild_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 1.0, 10.0, math.nan, math.inf, -math.inf]),
)
wild_values = st.one_of(
    wild_floats, st.integers(-3, 5), st.none(), st.text(max_size=3), st.booleans(),
    st.lists(wild_floats, max_size=5), st.lists(st.lists(wild_floats, max_size=3), max_size=3),
    st.sampled_from([np.zeros((2, 2)), np.ones((1, 8)), np.ones(4), np.zeros((0,)), {"a": 1}]),
)  # fmt: skip
DOCUMENTED = (ValueError, TypeError)
FUZZ_COUNT: dict[str, int] = {}


def mostly(valid, wild=wild_values):
    """`valid` three times in four, else a wild value (keeps the accept path exercised)."""
    return st.integers(0, 3).flatmap(lambda i: wild if i == 0 else valid)


def gain(n: int):
    return st.one_of(st.floats(0.0, 50.0), st.lists(st.floats(0.0, 50.0), min_size=n, max_size=n))


@st.composite
def references(draw, n: int):
    kind = draw(st.sampled_from(["setpoint", "step", "quintic", "sinusoid", "pwl", "wild"]))
    q = mostly(st.lists(st.floats(-3, 3), min_size=n, max_size=n))
    try:
        if kind == "setpoint":
            return R.setpoint(draw(q))
        if kind == "step":
            return R.step(draw(q), draw(q), draw(mostly(st.floats(0, 1), wild_floats)))
        if kind == "quintic":
            return R.quintic(draw(q), draw(q), draw(mostly(st.floats(0.01, 1), wild_floats)))
        if kind == "sinusoid":
            return R.sinusoid(draw(q), draw(mostly(st.floats(0, 10), wild_floats)))
        if kind == "pwl":
            return R.piecewise_linear(
                draw(mostly(st.just([0.0, 0.5]))), draw(mostly(st.just([[0.0] * n, [1.0] * n])))
            )  # noqa: E501
    except DOCUMENTED:
        return 0.0
    return draw(wild_values)


TARGETS = {
    # name: (model, strategy of a zero-argument constructor)
}


def target(name: str, model: fa.Model):
    def register(fn):
        TARGETS[name] = (model, st.composite(fn))
        return fn

    return register


@target("OpenLoop", LINK)
def _target_1(draw):
    u = draw(mostly(st.lists(st.floats(-10, 10), min_size=1, max_size=4), wild_values))
    return lambda: C.OpenLoop(u)


@target("StateFeedback", LINK)
def _target_2(draw):
    k = draw(mostly(st.just(np.ones((1, 8)))))
    kw = draw(st.dictionaries(st.sampled_from(["x_ref", "u_ff", "u_max", "u_min", "wrap_angles"]),
                              wild_values, max_size=2))  # fmt: skip
    return lambda: C.StateFeedback(k, **kw)


@target("JointPD", LINK)
def _target_3(draw):
    r, kp, kd = draw(references(1)), draw(mostly(gain(1))), draw(mostly(gain(1)))
    gc = draw(mostly(st.booleans()))
    return lambda: C.JointPD(r, kp, kd, gravity_compensation=gc)


@target("JointPDStrainFeedback", LINK)
def _target_4(draw):
    args = [draw(mostly(st.floats(-5, 50), wild_floats)) for _ in range(5)]
    u_max = draw(mostly(st.none()))
    return lambda: C.JointPDStrainFeedback(*args, u_max=u_max)


@target("ComputedTorque", CHAIN)
def _target_5(draw):
    r, kp, kd = draw(references(2)), draw(mostly(gain(2))), draw(mostly(gain(2)))
    return lambda: C.ComputedTorque(r, kp, kd)


@target("CollocatedPFL", ACRO)
def _target_6(draw):
    r, kp, kd = draw(references(1)), draw(mostly(gain(1))), draw(mostly(gain(1)))
    return lambda: C.CollocatedPFL(r, kp, kd)


@target("NonCollocatedPFL", ACRO)
def _target_7(draw):
    r, kp, kd = draw(references(1)), draw(mostly(gain(1))), draw(mostly(gain(1)))
    det_min = draw(mostly(st.floats(0, 1), wild_floats))
    singular = draw(mostly(st.sampled_from(["zero", "nan"])))
    return lambda: C.NonCollocatedPFL(r, kp, kd, det_min=det_min, singular=singular)


@target("EnergySwingUp", ACRO)
def _target_8(draw):
    ks = [draw(mostly(st.floats(0, 50), wild_floats)) for _ in range(4)]
    q_top = draw(mostly(st.just((math.pi, 0.0))))
    return lambda: C.EnergySwingUp(*ks, q_top=q_top)


@target("swing_up_and_balance", ACRO)
def _target_9(draw):
    kw = draw(st.dictionaries(st.sampled_from(["u_max", "k1", "k2", "k3", "Q", "R", "level",
                                               "x_top"]), wild_values, max_size=2))  # fmt: skip
    return lambda: C.swing_up_and_balance(ACRO, **kw)


@target("Saturated", LINK)
def _target_10(draw):
    inner = draw(mostly(st.just(C.JointPD(0.0, 1.0, 1.0))))
    u_max, u_min = draw(mostly(st.floats(0, 10))), draw(mostly(st.none()))
    return lambda: C.Saturated(inner, u_max, u_min)


@target("Switching", LINK)
def _target_11(draw):
    a = draw(mostly(st.just(C.ZeroInput())))
    b = draw(mostly(st.just(C.JointPD(0.0, 1.0, 1.0))))
    center = draw(mostly(st.just(np.zeros(8))))
    if draw(st.booleans()):
        scale = draw(mostly(st.floats(0.01, 10)))
        return lambda: C.Switching(a, b, C.ball(center, scale))
    p, level = draw(mostly(st.just(np.eye(8)))), draw(mostly(st.floats(0, 10), wild_floats))
    return lambda: C.Switching(a, b, C.quadratic(center, p, level))


@target("SeedBackstepping", ACRO)
def _target_12(draw):
    ks = [draw(mostly(st.floats(0.01, 20), wild_floats)) for _ in range(4)]
    return lambda: C.SeedBackstepping(*ks)


@target("FlexibleJointBackstepping", ARM)
def _target_13(draw):
    ps = [draw(mostly(st.floats(0.01, 50), wild_floats)) for _ in range(4)]
    gains = draw(mostly(st.lists(st.floats(0.1, 10), min_size=4, max_size=4)))
    q1_ref = draw(mostly(st.floats(-3, 3), wild_floats))
    return lambda: C.FlexibleJointBackstepping(*ps, gains=gains, q1_ref=q1_ref)


@target("LuenbergerObserver", LINK)
def _target_14(draw):
    arrays = dict(A=A4, B=B4, C=C4, L=np.ones(4), K=np.ones((1, 4)))
    for key in draw(st.lists(st.sampled_from(sorted(arrays)), max_size=1)):
        arrays[key] = draw(wild_values)
    kw = dict(period=1e-3, C_meas=np.eye(1, 8))
    kw |= draw(st.dictionaries(
        st.sampled_from(["period", "C_meas", "x_op", "u_op", "xhat0", "u_max", "u_min",
                         "noise_std", "seed", "wrap_angles"]), wild_values, max_size=1,
    ))  # fmt: skip
    return lambda: C.LuenbergerObserver(*arrays.values(), **kw)


@target("Shaper", LINK)
def _target_15(draw):
    omega, zeta = draw(mostly(st.floats(0.5, 100), wild_floats)), draw(mostly(st.floats(0, 0.9)))
    kind = draw(st.sampled_from([C.ZVShaper, C.ZVDShaper]))

    def make():
        shaper = kind(omega, zeta)
        return C.JointPD(R.quintic(0.0, 1.0, 0.01).shaped(shaper), 5.0, 1.0)

    return make


def run_target(name: str, make) -> None:
    model, _ = TARGETS[name]
    FUZZ_COUNT[name] = FUZZ_COUNT.get(name, 0) + 1
    try:
        ctrl = make()
        res = fa.rollout(model, ctrl, np.full(model.nx, 0.05), dt=1e-3, steps=20)
    except DOCUMENTED:
        # Constructor or build (sizes are checked against the model there).
        return
    FUZZ_COUNT[name + " accepted"] = FUZZ_COUNT.get(name + " accepted", 0) + 1
    assert res.status[0] in fa.STATUS_NAMES
    assert_status_matches_records(res, 20)


@pytest.mark.parametrize("name", sorted(TARGETS))
@FUZZ
@given(data=st.data())
def test_fuzz_controller_constructors(name, data) -> None:
    make = data.draw(TARGETS[name][1]())
    run_target(name, make)


def test_fuzzing_had_accepted_cases() -> None:
    # Runs after the fuzz tests of this file (pytest keeps file order): the counters show the
    # fuzzing reached past validation for every target, not only into refusals.
    assert_fuzz_accepted(FUZZ_COUNT)
