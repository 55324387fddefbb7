"""Generalized-force disturbances (issue 16): `M qdd + h = B u + e_k d(t)` on any coordinate,
a joint angle or a flexible link's modal coordinate, added by the rollout engine.

Independent truths: the static deflection `K^-1 f` with `K` read from the model's elastic
energy (a code path apart from the dynamics); the power balance `dE/dt = qdot^T f` of the
undamped link, with the work summed exactly over the held force; a force on an actuated
joint against the same signal at the input (the other code path, `B u`).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C

# docs/design.md's example link.
LINK = dict(length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1,
            tip_mass=0.1)  # fmt: skip


def _link(modes: int, zeta: float, stiffening: bool = False) -> fa.FlexibleLink:
    return fa.FlexibleLink(**LINK, modes=modes, damping_ratio=zeta).replace(
        centrifugal_stiffening=stiffening
    )


def _stiffness(model) -> np.ndarray:
    """`K` of the modal coordinates from the potential energy `delta^T K delta / 2` (no
    gravity: the link is horizontal), by polarization of the quadratic form."""
    n = model.nq - 1

    def V(delta):
        return model.energy(np.concatenate([[0.0], delta, np.zeros(model.nq)]))[1]

    E = np.eye(n)
    K = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            K[i, j] = V(E[i] + E[j]) - V(E[i]) - V(E[j]) if i != j else 2.0 * V(E[i])
    return K


def test_a_constant_modal_force_settles_at_the_static_deflection() -> None:
    # The linear link with modal damping (zeta = 0.3: the slowest mode decays at about
    # 3.5 /s, so after 12 s the transient is below 1e-15 of the deflection); the hub is free
    # and no torque acts on it, so the modes settle at K delta = f, the joint where the
    # conserved angular momentum leaves it.
    model = _link(3, 0.3)
    f = np.array([0.05, -0.02, 0.01])  # on the three modal coordinates
    items = [C.Step(0.0, fk, k + 1, "coordinate") for k, fk in enumerate(f)]
    res = fa.rollout(model, C.Disturbed(C.ZeroInput(), items), np.zeros(model.nx),
                     dt=1e-3, steps=12000, record_every=1000)  # fmt: skip
    assert res.status[0] == "ok"
    delta = res.x[0, -1, 1 : model.nq]
    predicted = np.linalg.solve(_stiffness(model), f)
    # Measured relative difference 4e-15 (rounding of the solve and the energy).
    assert np.max(np.abs(delta - predicted)) <= 1e-10 * np.max(np.abs(predicted))
    assert np.max(np.abs(res.x[0, -1, model.nq :])) < 1e-12
    # The static deflection is of the size f / K (not a vanishing effect).
    assert np.max(np.abs(predicted)) > 5e-4


@pytest.mark.parametrize("stiffening", [False, True])
def test_the_work_of_the_force_equals_the_energy_change(stiffening: bool) -> None:
    # Undamped, no input: dE/dt = qdot^T f. f is held constant over each control period, so
    # its work there is f (q(t_b) - q(t_a)) exactly; the only error is RK4's (dt = 1e-4 s
    # against the fastest mode's 64.5 rad/s: h w = 0.0065, a relative energy error of the
    # order (h w)^4 / 120 ~ 1e-11 per unit time).
    model = _link(2, 0.0, stiffening)
    items = [C.Step(0.05, 0.3, 0, "coordinate"), C.Pulse(0.1, 0.2, 2.0, 1, "coordinate"),
             C.Pulse(0.15, 0.1, -1.0, 2, "coordinate")]  # fmt: skip
    dt, steps = 1e-4, 4000
    res = fa.rollout(model, C.Disturbed(C.ZeroInput(), items), np.zeros(model.nx),
                     dt=dt, steps=steps)  # fmt: skip
    assert res.status[0] == "ok"
    t = np.arange(steps) * dt
    force = np.zeros((steps, model.nq))
    force[:, 0] = np.where(t >= 0.05, 0.3, 0.0)
    force[:, 1] = np.where((t >= 0.1) & (t < 0.1 + 0.2), 2.0, 0.0)
    force[:, 2] = np.where((t >= 0.15) & (t < 0.15 + 0.1), -1.0, 0.0)
    q = res.x[0, :, : model.nq]
    work = float(np.sum(force * np.diff(q, axis=0)))
    energy = np.array([sum(model.energy(x)) for x in res.x[0]])
    change = energy[-1] - energy[0]
    # Measured relative difference 8e-15 (linear) and 4e-15 (stiffened); the work is 0.09 J.
    assert abs(work) > 1e-2
    assert abs(change - work) <= 1e-10 * abs(work), (change, work)
    # Along the way too: the energy follows the cumulative work.
    cumulative = np.concatenate([[0.0], np.cumsum(np.sum(force * np.diff(q, axis=0), axis=1))])
    assert np.max(np.abs(energy - energy[0] - cumulative)) <= 1e-10 * abs(work)


def test_a_force_on_the_actuated_joint_equals_the_same_input_disturbance() -> None:
    # The hub angle is the coordinate the link's input acts on (B = e_0): the same step,
    # pulse and seeded noise on coordinate 0 or on input 0 give the same motion. The
    # generalized force adds M^-1 f to the model's accelerations (one extra solve), the input
    # goes through B u inside them: the results agree to rounding, not bit for bit.
    model = _link(2, 0.02)
    inner = C.StateFeedback(fa.lqr(model, np.zeros(model.nx), np.eye(model.nx), np.eye(1)))
    shapes = [C.Step(0.1, 0.5), C.Pulse(0.3, 0.05, -2.0)]
    noise = [C.Noise(0.2, 30.0)]

    def run(channel: str, items):
        items = [type(d)(**{**d.__dict__, "channel": channel}) for d in items]
        return fa.rollout(model, C.Disturbed(inner, items, seed=7), np.zeros((3, model.nx)),
                          dt=1e-3, steps=2000)  # fmt: skip

    for items in (shapes, shapes + noise):
        a, b = run("coordinate", items), run("input", items)
        scale = np.max(np.abs(b.x))
        assert scale > 0.05
        # Measured max difference 6e-16 of the motion's size (0.54 rad).
        assert np.max(np.abs(a.x - b.x)) <= 1e-12 * scale
    # The recorded input is the controller's: the input disturbance is in it, the force not,
    # so without noise the two differ by the step and the pulse.
    a, b = run("coordinate", shapes), run("input", shapes)
    t = np.arange(2001) * 1e-3
    d = np.where(t >= 0.1, 0.5, 0.0) + np.where((t >= 0.3) & (t < 0.35), -2.0, 0.0)
    assert np.max(np.abs(b.u[:, :, 0] - a.u[:, :, 0] - d)) < 1e-12


def test_the_noise_force_is_seeded_per_rollout_and_thread_independent() -> None:
    model = _link(2, 0.02)
    items = [C.Noise(0.5, 40.0, 1, "coordinate")]

    def run(seed: int, threads: int):
        return fa.rollout(model, C.Disturbed(C.ZeroInput(), items, seed=seed),
                          np.zeros((4, model.nx)), dt=1e-3, steps=500, threads=threads)  # fmt: skip

    a, b, c = run(1, 1), run(1, 2), run(2, 1)
    assert a.x.tobytes() == b.x.tobytes()
    assert not np.array_equal(a.x[0], a.x[1])  # each rollout its own realization
    assert not np.array_equal(a.x, c.x)
    assert np.max(np.abs(a.x[:, :, 1])) > 1e-4


def test_no_disturbance_leaves_the_rollout_bit_identical() -> None:
    # A Disturbed with only a zero-amplitude force is still on the force path; without any
    # generalized force the engine adds nothing.
    model = _link(2, 0.02, stiffening=True)
    inner = C.StateFeedback(fa.lqr(model, np.zeros(model.nx), np.eye(model.nx), np.eye(1)))
    x0 = np.full(model.nx, 0.01)
    plain = fa.rollout(model, inner, x0, dt=1e-3, steps=500)
    zero = fa.rollout(model, C.Disturbed(inner, [C.Step(0.0, 0.0, 1, "coordinate")]), x0,
                      dt=1e-3, steps=500)  # fmt: skip
    assert plain.x.tobytes() == zero.x.tobytes() and plain.u.tobytes() == zero.u.tobytes()


def test_bad_generalized_forces_are_named() -> None:
    model = _link(2, 0.0)
    bad = C.Disturbed(C.ZeroInput(), [C.Step(0.0, 1.0, 3, "coordinate")])
    with pytest.raises(ValueError, match=r"disturbance 0 index = 3 is invalid.*< nq"):
        fa.rollout(model, bad, np.zeros(model.nx), dt=1e-3, steps=10)
    with pytest.raises(ValueError, match=r"channel = 'modal' is invalid"):
        modal = C.Disturbed(C.ZeroInput(), [C.Step(0.0, 1.0, 1, "modal")])
        fa.rollout(model, modal, np.zeros(model.nx), dt=1e-3, steps=10)
    # Only the outermost controller's force reaches the dynamics: a nested one is refused.
    forced = C.Disturbed(C.ZeroInput(), [C.Step(0.0, 1.0, 1, "coordinate")])
    nested = C.Disturbed(forced, [C.Step(0.0, 1.0, 0)])
    with pytest.raises(ValueError, match=r"inner.*generalized-force disturbances"):
        fa.rollout(model, nested, np.zeros(model.nx), dt=1e-3, steps=10)
    with pytest.raises(ValueError, match=r"the Simulator does not apply them"):
        fa.Simulator(model, np.zeros(model.nx), dt=1e-3, controller=forced)


def test_a_population_refuses_members_with_generalized_forces() -> None:
    # The engine applies the outermost controller's force; the registry refuses a forced member
    # inside a combinator, naming the remedy (the Rust `Population` itself passes the active
    # member's force on, see `control/population.rs`).
    model = _link(3, 0.05)
    members = [C.Disturbed(C.ZeroInput(), [C.Step(0.0, 0.05, 1, "coordinate")]), C.ZeroInput()]
    with pytest.raises(ValueError, match="members = a controller with generalized-force"):
        fa.rollout(model, C.Population(members, 1), np.zeros((2, model.nx)), dt=1e-3, steps=10)
