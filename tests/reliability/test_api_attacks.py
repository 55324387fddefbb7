"""Attacks on the Python API (issue 13): each case must end in the documented error class with
a one-line message naming the argument, or in a checked result; never a signal, a hang or a
silent result. The cases of one test run together in one child process."""

from __future__ import annotations

import pytest
from reliability_harness import Case, assert_all_survive, run_cases

ARM = "arm = fa.TwoLinkArm(actuated=(True, True))\n"
ACRO = "a = fa.Acrobot.seed()\n"
RUN = "fa.rollout(a, C.ZeroInput(), a.upright(), dt=0.01, steps=5"

ARGUMENTS = [
    Case(
        "steps 10**30",
        ACRO + RUN.replace("steps=5", "steps=10**30") + ")",
        "ValueError",
        ("steps",),
    ),
    Case(
        "steps 2**64", ACRO + RUN.replace("steps=5", "steps=2**64") + ")", "ValueError", ("steps",)
    ),
    Case("steps -1", ACRO + RUN.replace("steps=5", "steps=-1") + ")", "ValueError", ("steps",)),
    Case("steps True", ACRO + RUN.replace("steps=5", "steps=True") + ")", "TypeError", ("steps",)),
    Case("threads 10**30", ACRO + RUN + ", threads=10**30)", "ValueError", ("threads",)),
    Case("threads 10**6", ACRO + RUN + ", threads=10**6)", "ValueError", ("threads", "1024")),
    Case(
        "record_every 2**70", ACRO + RUN + ", record_every=2**70)", "ValueError", ("record_every",)
    ),
    Case(
        "control_every float", ACRO + RUN + ", control_every=2.0)", "TypeError", ("control_every",)
    ),
    Case("dt complex", ACRO + RUN.replace("dt=0.01", "dt=1j") + ")", "TypeError", ("dt",)),
    Case("dt 10**400", ACRO + RUN.replace("dt=0.01", "dt=10**400") + ")", "ValueError", ("dt",)),
    Case(
        "rtol nan",
        ACRO + RUN + ", integrator='dopri5', rtol=float('nan'))",
        "ValueError",
        ("rtol",),
    ),
    Case("integrator 3", ACRO + RUN + ", integrator=3)", "TypeError", ("integrator",)),
    Case(
        "x0 None",
        ACRO + "fa.rollout(a, C.ZeroInput(), None, dt=0.01, steps=5)",
        "TypeError",
        ("x0", "None"),
    ),
    Case(
        "x0 complex",
        ACRO + "fa.rollout(a, C.ZeroInput(), a.upright() + 1j, dt=0.01, steps=5)",
        "TypeError",
        ("x0", "complex"),
    ),
    Case(
        "x0 list with None",
        ACRO + "fa.rollout(a, C.ZeroInput(), [3.1, None, 0, 0], dt=0.01, steps=5)",
        "TypeError",
        ("x0",),
    ),
    Case(
        "x0 string",
        ACRO + "fa.rollout(a, C.ZeroInput(), 'abc', dt=0.01, steps=5)",
        "TypeError",
        ("x0",),
    ),
    # A number where the 2-vector goes is a wrong type (issue 11: Rust's builder says so).
    Case("gravity 5.0", "fa.TwoLinkArm(gravity=5.0)", "TypeError", ("gravity", "5.0")),
    Case("gravity 3-vector", "fa.TwoLinkArm(gravity=(0, 1, 2))", "ValueError", ("gravity",)),
    Case("preset actuated", "fa.Acrobot.seed(actuated=(True, True))", "ValueError", ("actuated",)),
    Case(
        "pendubot preset actuated",
        "fa.Pendubot.spong1995(actuated=(False, True))",
        "ValueError",
        ("actuated",),
    ),
    Case(
        "boundary None",
        "fa.FlexibleLink(1.0, 1.0, 10.0, boundary=None)",
        "TypeError",
        ("boundary",),
    ),
    # Positive: what the presets can honour still works, with the kind's actuation.
    Case(
        "preset ok", "r = fa.Acrobot.seed(m2=7.0)\nresult = r.nu == 1 and r.params.m2 == 7.0", None
    ),
]

CALLBACKS = [
    Case(
        f"callback {label} N={n}",
        ARM
        + f"""
U = np.arange({n} * 2, dtype=float).reshape({n}, 2)
def ctrl(t, x):
    return {expr}
fa.rollout(arm, C.Callback(ctrl), np.zeros(({n}, 4)), dt=0.01, steps=5)
""",
        exc,
        ("ctrl",),
    )
    for n in (1, 3)
    for label, expr, exc in [
        ("None", "None", "TypeError"),
        ("complex", "U * 1j", "TypeError"),
        ("strings", "U.astype(str)", "TypeError"),
        ("objects", "[[object(), 1.0]] * len(x)", "TypeError"),
        ("too wide", "np.zeros((len(x), 3))", "ValueError"),
        ("3-D", "U[None]", "ValueError"),
        ("scalar", "1.0", "ValueError"),
    ]
] + [
    # The reproducer: a transposed (nu, N) array has N * nu elements and 2-D.
    Case(
        "callback transposed",
        ARM
        + """
U = np.array([[1, -2], [.5, 0], [-1, 3.]])
def ctrl(t, x):
    return U.T.copy()
fa.rollout(arm, C.Callback(ctrl), np.zeros((3, 4)), dt=0.01, steps=50)
""",
        "ValueError",
        ("ctrl", "(3, 2)"),
    ),
    # Positive: (nu,) is broadcast to every rollout, and equals the explicit (N, nu) input.
    Case(
        "callback broadcast",
        ARM
        + """
x0 = np.zeros((3, 4))
b = fa.rollout(arm, C.Callback(lambda t, x: np.array([1.0, -2.0])), x0, dt=0.01, steps=20)
e = fa.rollout(arm, C.Callback(lambda t, x: np.tile([1.0, -2.0], (3, 1))), x0, dt=0.01,
               steps=20)
result = np.array_equal(b.x, e.x) and b.ok.all() and (b.u[:, :-1] == [1.0, -2.0]).all()
""",
        None,
    ),
]

STATUS = [
    # A velocity of 1e160 makes the bias forces (~qdot^2) overflow inside the first RK4 stage:
    # a numerical blow-up (non_finite), not an invalid mass matrix (model_error).
    Case(
        f"stage overflow {kind}",
        f"""
m = {model}
x0 = np.zeros(m.nx); x0[m.nq] = 1e160
r = fa.rollout(m, C.ZeroInput(), x0, dt=0.01, steps=5, state_bound=1e308)
result = r.status.tolist() == ["non_finite"] and r.fail_step[0] == 1
""",
        None,
    )
    for kind, model in [
        ("flexible_link", "fa.FlexibleLink.classic()"),
        ("two_link", "fa.TwoLinkArm(actuated=(True, True))"),
        ("chain", "fa.PlanarChain([fa.Link.rigid(1, 1), fa.Link.rigid(1, 1)])"),
    ]
] + [
    # The same blow-up on the 4-lane SIMD path (two-link arms under state feedback) agrees.
    Case(
        "stage overflow simd",
        """
m = fa.TwoLinkArm(actuated=(True, True))
x0 = np.zeros((5, 4)); x0[:, 2] = 1e160; x0[0, 2] = 0.0
r = fa.rollout(m, C.StateFeedback(np.zeros((2, 4))), x0, dt=0.01, steps=5, state_bound=1e308)
result = r.status.tolist() == ["ok"] + ["non_finite"] * 4
""",
        None,
    ),
]

ZERO_DYNAMICS = [
    # Issue 13 item 10: unstable zero dynamics from a small state stop at the state bound
    # with a status, instead of integrating for minutes.
    Case(
        "zero dynamics diverge",
        """
from flexarm import analysis
link = fa.FlexibleLink.classic()
zd = analysis.zero_dynamics(link, np.zeros(link.nx), "tip_angle")
res = zd.simulate(1e-3 * np.ones(zd.n_eta), np.zeros(zd.n_eta), (0.0, 100.0))
result = (res.outcome == "diverged" and res.status == 1 and res.t[-1] < 100.0
          and abs(np.abs(res.y[:, -1]).max() - 1e6) < 1.0)
""",
        None,
    ),
]


@pytest.mark.parametrize(
    "cases", [ARGUMENTS, CALLBACKS, STATUS, ZERO_DYNAMICS],
    ids=["arguments", "callbacks", "status", "zero_dynamics"],
)  # fmt: skip
def test_api_attacks(cases) -> None:
    assert_all_survive(cases, run_cases(cases, timeout=300))
