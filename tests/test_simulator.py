"""`fa.Simulator` (the persistent batch) against `fa.rollout` (the same engine in one call),
bit for bit; the batched model queries against the single calls; bad input."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import flexarm as fa
from flexarm.controllers import OpenLoop
from flexarm.rollout import INTEGRATORS


def _flexible_link() -> fa.FlexibleLink:
    # Without centrifugal stiffening: the tests start from random modal coordinates up to 0.3,
    # beyond the range where the stiffened model's mass matrix stays positive definite
    # (docs/large_deflection.md); the equality of the simulator and the rollout is the same.
    return fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, damping_ratio=0.02,
                           centrifugal_stiffening=False)  # fmt: skip


def _models() -> list[fa.Model]:
    link = _flexible_link()
    return [
        fa.Acrobot.gymnasium(),
        link,
        fa.PlanarChain(
            [
                fa.Link.flexible(1.0, 1.0, 10.0, modes=2, tip_mass=0.2, damping_ratio=0.01),
                fa.Link.rigid(1.0, 0.5).passive(),
            ]
        ),
        fa.FlexibleJointArm.single_link(1.0, 1.0, motor_inertia=0.1, stiffness=50.0),
    ]


def _stepped(sim: fa.Simulator, u: np.ndarray) -> np.ndarray:
    """`(N, T + 1, nx)`: the initial states, then the state after each of the `T` steps."""
    xs = [sim.state.copy()]
    for k in range(u.shape[1]):
        xs.append(sim.step(np.ascontiguousarray(u[:, k])).copy())
    return np.stack(xs, axis=1)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_steps_equal_rollout_bit_for_bit(integrator: str) -> None:
    # Per-rollout models (three acrobots of different masses) and a held input over three
    # sample intervals per step: every recorded state of the one-call rollout equals the
    # state after the same number of steps, to the last bit.
    models = [fa.Acrobot.gymnasium(m2=m) for m in (1.0, 1.2, 0.8)]
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-0.5, 0.5, (3, 4))
    t, every = 40, 3
    u = rng.uniform(-2.0, 2.0, (3, t, 1))
    res = fa.rollout(models, OpenLoop(u), x0, dt=0.01, steps=t * every, control_every=every,
                     record_every=every, integrator=integrator)  # fmt: skip
    sim = fa.Simulator(models, x0, dt=0.01, control_every=every, integrator=integrator)
    assert np.array_equal(_stepped(sim, u), res.x)
    assert list(sim.status) == ["ok"] * 3
    assert list(sim.steps_taken) == [t * every] * 3


@pytest.mark.parametrize("index", range(4))
def test_every_model_kind_and_outputs_equal_rollout(index: int) -> None:
    model = _models()[index]
    rng = np.random.default_rng(index)
    n, t = 2, 15
    x0 = np.hstack([rng.uniform(-0.3, 0.3, (n, model.nq)), np.zeros((n, model.nq))])
    u = rng.uniform(-0.5, 0.5, (n, t, model.nu))
    names = ["tip_position", "energy", "joint:0"]
    res = fa.rollout(model, OpenLoop(u), x0, dt=0.002, steps=t * 2, control_every=2,
                     record_every=2, integrator="rosenbrock", outputs=names)  # fmt: skip
    sim = fa.Simulator(model, x0, dt=0.002, control_every=2, integrator="rosenbrock",
                       outputs=names)  # fmt: skip
    assert sim.output_names == res.output_names
    ys = [sim.outputs.copy()]
    for k in range(t):
        sim.step(np.ascontiguousarray(u[:, k]))
        ys.append(sim.outputs.copy())
    assert np.array_equal(sim.state, res.x_final)
    assert np.array_equal(np.stack(ys, axis=1), res.y)


def test_reset_in_the_middle_starts_a_fresh_rollout() -> None:
    # After 10 steps rollouts 0 and 2 restart from new states; from there they follow the
    # rollout that starts from those states (dopri5: its step-size memory is reset too),
    # while rollout 1 carries on along its original trajectory.
    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(7)
    x0, x_new = rng.uniform(-0.4, 0.4, (2, 3, 4))
    t, k0 = 25, 10
    u = rng.uniform(-1.0, 1.0, (3, t, 1))
    kw = dict(dt=0.02, control_every=2, integrator="dopri5")
    sim = fa.Simulator(model, x0, **kw)
    before = _stepped(sim, u[:, :k0])
    mask = np.array([True, False, True])
    sim.reset(x_new, mask=mask)
    assert list(sim.steps_taken) == [0, 2 * k0, 0]
    after = _stepped(sim, u[:, k0:])
    original = fa.rollout(model, OpenLoop(u), x0, steps=2 * t, record_every=2, **kw).x
    fresh = fa.rollout(model, OpenLoop(u[:, k0:]), x_new, steps=2 * (t - k0), record_every=2,
                       **kw).x  # fmt: skip
    assert np.array_equal(before, original[:, : k0 + 1])
    assert np.array_equal(after[mask], fresh[mask])
    assert np.array_equal(after[1], original[1, k0:])


def test_large_batches_run_in_parallel_with_the_same_bits() -> None:
    # N * control_every * nx = 1100 * 4 * 4 is above the threshold where the interpreter is
    # released and the rollouts are spread over threads: the same bits as one thread and as
    # the one-call rollout.
    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(3)
    n, t = 1100, 4
    x0 = rng.uniform(-1.0, 1.0, (n, 4))
    u = rng.uniform(-1.0, 1.0, (n, t, 1))
    res = fa.rollout(model, OpenLoop(u), x0, dt=0.01, steps=4 * t, control_every=4,
                     record_every=0)  # fmt: skip
    finals = []
    for threads in (1, 2):
        sim = fa.Simulator(model, x0, dt=0.01, control_every=4, threads=threads)
        for k in range(t):
            sim.step(np.ascontiguousarray(u[:, k]))
        finals.append(sim.state.copy())
    assert np.array_equal(finals[0], res.x_final)
    assert np.array_equal(finals[1], res.x_final)


def team_helpers() -> int | None:
    """Live helper threads of simulator thread teams in this process (None off Linux)."""
    tasks = Path("/proc/self/task")
    if not tasks.is_dir():
        return None
    names = []
    for comm in tasks.glob("*/comm"):
        try:
            names.append(comm.read_text())
        except OSError:  # a thread that exited meanwhile
            continue
    return sum(name.startswith("flexarm-sim-") for name in names)


@pytest.mark.parametrize("n", [1, 7, 64, 1024])
def test_the_thread_team_gives_the_rollout_bits_for_any_thread_count(n: int) -> None:
    # `control_every` puts N * control_every * nx at the parallel threshold (4096 state
    # updates), so N = 7, 64, 1024 step on the simulator's thread team (the calling thread
    # and threads - 1 helpers claiming lane groups); N = 1 steps alone. A state beyond the
    # bound stops one rollout in a chunk either thread may run (the Rust test adds a NaN
    # input, which `OpenLoop` refuses). Every thread count gives `fa.rollout`'s final states
    # and statuses bit for bit.
    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(n)
    every, t = -(-4096 // (4 * n)), 3
    x0 = rng.uniform(-0.5, 0.5, (n, 4))
    u = rng.uniform(-1.0, 1.0, (n, t, 1))
    if n > 1:
        x0[n - 1, 2] = 40.0
    kw = dict(dt=0.002, control_every=every, state_bound=30.0)
    res = fa.rollout(model, OpenLoop(u), x0, steps=every * t, record_every=0, **kw)
    for threads in (1, 2, 3):
        helpers = team_helpers()
        sim = fa.Simulator(model, x0, threads=threads, **kw)
        if helpers is not None:
            # A new thread names itself once it runs: wait for that (up to 5 s).
            want, deadline = helpers + (threads - 1 if n >= 4 else 0), time.monotonic() + 5.0
            while team_helpers() != want and time.monotonic() < deadline:
                time.sleep(0.001)
            assert team_helpers() == want, threads
        for k in range(t):
            sim.step(np.ascontiguousarray(u[:, k]))
        assert np.array_equal(sim.state, res.x_final), threads
        assert np.array_equal(sim.status, res.status), threads
        del sim
    if n > 1:
        assert res.status[n - 1] == "diverged"


def test_status_as_rollout_and_reset_revives() -> None:
    # A state bound that the fast rollout crosses: it stops as `fa.rollout` stops it (same
    # status, same sample index, same last good state, NaN outputs) while the others go on;
    # a NaN input stops its rollout before any integration; a reset revives both.
    model = fa.Acrobot.gymnasium()
    x0 = np.array([[0.1, 0.0, 0.0, 0.0], [0.1, 0.0, 8.0, 0.0], [0.2, 0.0, 0.0, 0.0]])
    u = np.zeros((3, 30, 1))
    u[1] = 100.0
    res = fa.rollout(model, OpenLoop(u), x0, dt=0.01, steps=30, record_every=0, state_bound=9.0)
    assert res.status[1] == "diverged" and 0 < res.fail_step[1] < 30
    sim = fa.Simulator(model, x0, dt=0.01, state_bound=9.0, outputs=["joint"])
    for k in range(29):
        sim.step(np.ascontiguousarray(u[:, k]))
    bad = np.ascontiguousarray(u[:, 29])
    bad[2, 0] = np.nan
    before = sim.state[2].copy()
    sim.step(bad)
    assert list(sim.status[:2]) == list(res.status[:2])
    assert sim.fail_step[1] == res.fail_step[1] and res.status[1] == "diverged"
    assert np.array_equal(sim.state[:2], res.x_final[:2])
    assert np.isnan(sim.outputs[1]).all() and not np.isnan(sim.outputs[0]).any()
    assert sim.status[2] == "non_finite" and sim.fail_step[2] == 29
    assert np.array_equal(sim.state[2], before)
    sim.reset(x0)
    assert list(sim.status) == ["ok"] * 3 and np.array_equal(sim.state, x0)


def test_state_is_a_read_only_live_view_and_out_copies() -> None:
    model = fa.Acrobot.gymnasium()
    sim = fa.Simulator(model, np.zeros(4), n=2, dt=0.01)
    view = sim.state
    returned = sim.step(np.ones((2, 1)))
    assert np.shares_memory(view, returned) and np.array_equal(view, returned)
    with pytest.raises(ValueError, match="read-only"):
        view[0, 0] = 1.0
    out = np.empty((2, 4))
    assert sim.step(np.ones((2, 1)), out) is out
    assert np.array_equal(out, sim.state) and not np.shares_memory(out, view)
    # `u` that is not float64 C-contiguous is converted once (same result as the fast path).
    a = fa.Simulator(model, np.zeros(4), n=2, dt=0.01)
    b = fa.Simulator(model, np.zeros(4), n=2, dt=0.01)
    a.step(np.array([[0.5], [-0.5]]))
    b.step([0.5, -0.5])
    assert np.array_equal(a.state, b.state)


def test_bad_input_names_the_argument() -> None:
    model = fa.Acrobot.gymnasium()
    sim = fa.Simulator(model, np.zeros((3, 4)), dt=0.01)
    with pytest.raises(ValueError, match=r"u must have shape \(3, 1\), got \[2, 1\]"):
        sim.step(np.zeros((2, 1)))
    with pytest.raises(TypeError, match="u: cannot convert"):
        sim.step("fast")
    with pytest.raises(ValueError, match=r"x0\[1, 2\] = NaN is invalid"):
        sim.reset(np.array([[0, 0, 0, 0], [0, 0, np.nan, 0], [0, 0, 0, 0.0]]))
    # A NaN in a row the mask leaves alone is not looked at.
    sim.reset(np.array([[0, 0, 0, 0], [0, 0, np.nan, 0], [0, 0, 0, 0.0]]),
              mask=np.array([True, False, True]))  # fmt: skip
    with pytest.raises(ValueError, match=r"mask must have shape \(3,\)"):
        sim.reset(np.zeros(4), mask=np.array([True, False]))
    with pytest.raises(ValueError, match=r"out must have shape \(3, 4\)"):
        sim.step(np.zeros((3, 1)), np.empty((2, 4)))
    with pytest.raises(ValueError, match=r"x0\[0, 1\] = inf is invalid"):
        fa.Simulator(model, np.array([0.0, np.inf, 0, 0]), dt=0.01)
    with pytest.raises(ValueError, match="dt"):
        fa.Simulator(model, np.zeros(4), dt=-1.0)
    with pytest.raises(ValueError, match="integrator"):
        fa.Simulator(model, np.zeros(4), dt=0.01, integrator="rk5")
    with pytest.raises(ValueError, match=r"outputs\[0\]"):
        fa.Simulator(model, np.zeros(4), dt=0.01, outputs=["tip"])
    with pytest.raises(ValueError, match="models"):
        fa.Simulator([model, model], np.zeros((3, 4)), dt=0.01)


@pytest.mark.parametrize("index", range(4))
def test_batched_queries_equal_single_calls(index: int) -> None:
    model = _models()[index]
    rng = np.random.default_rng(10 + index)
    n, nq = 5, model.nq
    x = rng.uniform(-0.6, 0.6, (n, 2 * nq))
    u = rng.uniform(-1.0, 1.0, (n, model.nu))
    q, qd = x[:, :nq], x[:, nq:]
    fd = model.forward_dynamics_batch(x, u)
    mm = model.mass_matrix_batch(q)
    bi = model.bias_batch(q, qd)
    bm = model.input_matrix_batch(q)
    en = model.energy_batch(x)
    tip = model.output_batch(x, "tip_position")
    joint0 = model.output_batch(x, "joint:0")
    a, b = model.linearization_batch(x, u)
    for i in range(n):
        assert np.array_equal(fd[i], model.forward_dynamics(x[i], u[i]))
        assert np.array_equal(mm[i], model.mass_matrix(q[i]))
        assert np.array_equal(bi[i], model.bias(q[i], qd[i]))
        assert np.array_equal(bm[i], model.input_matrix(q[i]))
        assert np.array_equal(en[i], np.array(model.energy(x[i])))
        assert np.array_equal(tip[i], model.output(x[i], "tip_position"))
        assert np.array_equal(joint0[i], model.output(x[i], "joint:0"))
        ai, bi_ = model.linearization(x[i], u[i])
        assert np.array_equal(a[i], ai) and np.array_equal(b[i], bi_)
    # The single-state queries take the same rows and give the batch's arrays (issue 18).
    assert np.array_equal(model.forward_dynamics(x, u), fd)
    assert np.array_equal(model.forward_dynamics(x.tolist(), u.tolist()), fd)
    assert np.array_equal(model.mass_matrix(q), mm)
    assert np.array_equal(model.bias(q, qd), bi)
    assert np.array_equal(model.input_matrix(q), bm)
    assert np.array_equal(model.energy(x), en)
    assert np.array_equal(model.output(x, "tip_position"), tip)
    assert np.array_equal(model.output(x, "joint:0"), joint0)
    a2, b2 = model.linearization(x, u)
    assert np.array_equal(a2, a) and np.array_equal(b2, b)
    with pytest.raises(ValueError, match=r"x\[1, 0\] = nan is not finite"):
        bad = x.copy()
        bad[1, 0] = np.nan
        model.forward_dynamics_batch(bad, u)
    with pytest.raises(ValueError, match=r"x\[1, 0\] = nan is not finite"):
        model.forward_dynamics(bad, u)
    with pytest.raises(ValueError, match=r"u must have shape \(5, "):
        model.forward_dynamics_batch(x, u[:2])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m, x: m.mass_matrix(x[:2]), r"q\[1\] = nan is not finite"),
        (lambda m, x: m.bias(x[:2], x[2:]), r"q\[1\] = nan is not finite"),
        (lambda m, x: m.input_matrix(x[:2]), r"q\[1\] = nan is not finite"),
        (lambda m, x: m.energy(x), r"x\[1\] = nan is not finite"),
        (lambda m, x: m.output(x, "tip_position"), r"x\[1\] = nan is not finite"),
        (lambda m, x: m.output_jacobian(x, "tip_position"), r"x\[1\] = nan is not finite"),
        (lambda m, x: m.forward_dynamics(x, np.zeros(1)), r"x\[1\] = nan is not finite"),
        (lambda m, x: m.native.forward_dynamics(x, np.zeros(1)), r"x\[1\] = nan is not finite"),
        (lambda m, x: m.bias(np.zeros(2), np.array([0.0, np.inf])), r"qd\[1\] = inf is not"),
    ],
)
def test_model_queries_refuse_non_finite_states(call, message) -> None:  # type: ignore[no-untyped-def]
    model = fa.Acrobot.gymnasium()
    x = np.array([0.1, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match=message):
        call(model, x)


def test_built_in_controller_equals_rollout() -> None:
    # `step()` without `u` runs the native law in Rust: the stateful energy swing-up that
    # switches once to LQR (one instance per rollout, kept between steps) and a plain state
    # feedback (which `fa.rollout` runs in SIMD lanes) give `fa.rollout`'s records bit for
    # bit; a reset restarts the instances with the rollouts.
    model = fa.Acrobot.spong1995()
    x0 = np.array([[0.05, 0.0, 0.0, 0.0], [-0.1, 0.05, 0.0, 0.0], [0.02, -0.02, 0.1, 0.0]])
    up = np.array([np.pi, 0.0, 0.0, 0.0])
    k = fa.lqr(model, up)
    t, every = 120, 5
    for ctrl in (
        fa.controllers.swing_up_and_balance(model),
        fa.controllers.StateFeedback(k, x_ref=up),
    ):
        res = fa.rollout(model, ctrl, x0, dt=0.002, steps=t * every, control_every=every,
                         record_every=every)  # fmt: skip
        sim = fa.Simulator(model, x0, dt=0.002, control_every=every, controller=ctrl)
        assert sim.has_controller
        xs = [sim.state.copy()] + [sim.step().copy() for _ in range(t)]
        assert np.array_equal(np.stack(xs, axis=1), res.x)
        sim.reset(x0)
        for _ in range(t):
            sim.step()
        assert np.array_equal(sim.state, res.x[:, -1])
    with pytest.raises(TypeError, match="u is required"):
        fa.Simulator(model, x0, dt=0.002).step()


def _unaligned(a: np.ndarray) -> np.ndarray:
    """A copy of `a` whose data starts one byte into its buffer (as Dask's zero-copy buffers
    may)."""
    out = np.ndarray(a.shape, dtype=np.float64, buffer=bytearray(a.nbytes + 1), offset=1)
    out[...] = a
    assert not out.flags.aligned
    return out


def test_step_reads_unaligned_strided_and_flat_inputs_as_the_plain_one() -> None:
    # The step reads a float64 C-contiguous aligned `u` in place; every other layout numpy can
    # convert (unaligned, strided, other byte order, `(N,)` for nu = 1, a list) is read as a
    # copy: the same states bit for bit, never a refusal.
    model = fa.Acrobot.gymnasium()
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-0.5, 0.5, (6, 4))
    u = rng.uniform(-1.0, 1.0, (6, 1))
    strided = np.zeros((6, 2))
    strided[:, ::2] = u
    variants = [_unaligned(u), strided[:, ::2], u.astype(">f8"), u[:, 0].copy(), u.tolist()]
    plain = fa.Simulator(model, x0, dt=0.05)
    want = [plain.step(u).copy() for _ in range(3)]
    for v in variants:
        sim = fa.Simulator(model, x0, dt=0.05)
        got = [sim.step(v).copy() for _ in range(3)]
        assert np.array_equal(np.stack(got), np.stack(want)), type(v)


@pytest.mark.parametrize("index", range(4))
def test_single_queries_reusing_the_workspace_equal_a_fresh_model(index: int) -> None:
    # A model object keeps one workspace for its queries: queries of every kind, interleaved,
    # repeated and from several threads at once, give the bits of the first query of a model
    # built afresh (whose workspace is new).
    from concurrent.futures import ThreadPoolExecutor

    model = _models()[index]
    rng = np.random.default_rng(20 + index)
    nq = model.nq
    xs = rng.uniform(-0.6, 0.6, (8, 2 * nq))
    us = rng.uniform(-1.0, 1.0, (8, model.nu))

    def queries(m: fa.Model, x: np.ndarray, u: np.ndarray) -> bytes:
        q, qd = x[:nq], x[nq:]
        parts = [m.forward_dynamics(x, u), m.mass_matrix(q), m.bias(q, qd), m.input_matrix(q),
                 np.array(m.energy(x)), m.output(x, "tip_position"),
                 np.array([m.dissipated_power(x)])]  # fmt: skip
        return b"".join(p.tobytes() for p in parts)

    want = [queries(_models()[index], x, u) for x, u in zip(xs, us, strict=True)]
    for _ in range(2):
        assert [queries(model, x, u) for x, u in zip(xs, us, strict=True)] == want
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda k: queries(model, xs[k % 8], us[k % 8]), range(64)))
    assert got == [want[k % 8] for k in range(64)]
