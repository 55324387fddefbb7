"""Reliability of the flexible models (issue 6, extended to the entry points that landed since):
every failure class named, divergence isolated per rollout, determinism, property tests and a
bounded fuzz of every model constructor.

Nothing here may crash the interpreter or let a Rust panic through (`flexarm.InternalError`):
bad input ends as `ValueError` / `TypeError` naming the argument, a model that cannot be
evaluated as `flexarm.NumericalError`, trouble during a rollout as a flagged status.
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from datetime import timedelta

import numpy as np
import pytest
from helpers import assert_fuzz_accepted, assert_status_matches_records
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import flexarm as fa

C = fa.controllers
PROPERTY = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,  # reproducible in CI; the seed is the test's name
    suppress_health_check=[HealthCheck.too_slow],
)
# A fuzz example must finish well inside this (they take milliseconds): a hang fails the test.
FUZZ = settings(
    max_examples=300,
    deadline=timedelta(seconds=20),
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


def link3() -> fa.FlexibleLink:
    return fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, modes=3)


# ---------------------------------------------------------------------------------------------
# Failure classes, each provoked and named.


@pytest.mark.parametrize(
    ("build", "match"),
    [
        # A rigid link with all its mass at the joint and no inertia: M = [[0]].
        (
            lambda: fa.PlanarChain([fa.Link.rigid(1.0, 1.0, com=0.0, inertia=0.0)]),
            r"mass matrix at q = 0 = a singular or indefinite matrix \(smallest diagonal entry "
            r"0e0\) is invalid: expected a positive definite matrix \(every joint needs inertia",
        ),
        # Explicit modal data whose coupling is 50x too large for its inertia: M(0) indefinite
        # although every field passes its own check.
        (
            lambda: fa.FlexibleLink.from_modal(inflated_coupling(), hub_inertia=0.1),
            r"mass matrix at q = 0 .* expected a positive definite matrix \(explicit modal data "
            r"needs modal_first_moment consistent with inertia and modal_mass\)",
        ),
        (
            lambda: fa.PlanarChain([fa.Link.from_modal(inflated_coupling())]),
            r"mass matrix at q = 0 .* is invalid",
        ),
        (
            lambda: fa.TwoLinkArm(lc2=0.0, I2=0.0),
            r"I2 \+ m2 lc2\^2 = 0 is invalid: expected > 0",
        ),
    ],
    ids=["point_mass_chain", "flexible_link_modal", "chain_modal", "two_link"],
)
def test_non_spd_mass_matrix_from_parameters_is_rejected(build, match) -> None:
    # Found by this file: the first three used to be accepted, and then every rollout failed
    # at step 0 with `model_error` and forward_dynamics raised NumericalError. They are now
    # rejected when built (flexcore `require_spd_at_rest`).
    with pytest.raises(ValueError, match=match):
        build()


def inflated_coupling() -> dict:
    parts = fa.modal_parts(1.0, 1.0, 10.0, 2)
    parts["modal_first_moment"] = parts["modal_first_moment"] * 50.0
    return parts


def test_the_same_link_with_inertia_is_accepted() -> None:
    chain = fa.PlanarChain([fa.Link.rigid(1.0, 1.0, com=0.0, inertia=0.0, joint_inertia=0.01)])
    assert chain.mass_matrix([0.0])[0, 0] == pytest.approx(0.01)
    fa.FlexibleLink.from_modal(fa.modal_parts(1.0, 1.0, 10.0, 2), hub_inertia=0.1)


def test_huge_deflection_loses_definiteness_as_model_error_at_its_step() -> None:
    # With centrifugal stiffening, M11 = J + delta' (Phi - K_c - m_p L G) delta falls as the
    # deflection grows (the second-order model holds for small deflections only): at about
    # half a link length of first-mode deflection M is indefinite.
    link = fa.FlexibleLink(1.0, 1.0, 10.0, 0.1, 0.1, modes=3, centrifugal_stiffening=True)
    assert np.linalg.eigvalsh(link.mass_matrix([0.0, 1.0, 0.0, 0.0])).min() < 0
    with pytest.raises(fa.NumericalError, match="mass matrix is not positive definite"):
        link.forward_dynamics([0.0, 1.0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(fa.NumericalError, match="mass matrix is not positive definite"):
        link.linearization([0.0, 1.0, 0, 0, 0, 0, 0, 0])
    x0 = np.zeros((10, 8))
    x0[:, 4] = 0.5  # hub spinning
    x0[:, 5] = np.linspace(0.0, 5.0, 10)  # modest first-mode rates
    bad = x0.copy()
    bad[3, 5] = 200.0  # a first-mode rate that throws the tip far out
    run = dict(dt=1e-4, steps=2000)
    res = fa.rollout(link, C.ZeroInput(), bad, **run)
    ref = fa.rollout(link, C.ZeroInput(), x0, **run)
    assert res.status[3] == "model_error" and res.fail_step[3] == 37
    assert np.isfinite(res.x[3, :37]).all() and np.isnan(res.x[3, 37:]).all()
    keep = np.arange(10) != 3
    assert (res.status[keep] == "ok").all()
    assert res.x[keep].tobytes() == ref.x[keep].tobytes()


def test_nan_state_is_named() -> None:
    # Found by this file: a NaN state reached the Cholesky solve and came back as the
    # misleading "mass matrix is not positive definite"; it is now a ValueError naming it.
    link = link3()
    x = np.zeros(8)
    x[2] = np.nan
    with pytest.raises(ValueError, match=r"x\[2\] = nan is not finite"):
        link.forward_dynamics(x)
    with pytest.raises(ValueError, match=r"x\[2\] = nan is not finite"):
        link.linearization(x)
    with pytest.raises(ValueError, match=r"u\[0\] = inf is not finite"):
        link.forward_dynamics(np.zeros(8), [np.inf])
    with pytest.raises(ValueError, match=r"x0\[0, 2\] = nan is not finite"):
        fa.rollout(link, C.ZeroInput(), x, dt=1e-3, steps=5)
    # Issue 13 item 8: the other model queries refuse a non-finite state the same way (they
    # used to propagate NaN); the energies of a failed rollout's NaN tail are the recorded
    # outputs (`outputs=["energy"]`, NaN there: tests/test_rollout_outputs.py).
    with pytest.raises(ValueError, match=r"x\[2\] = nan is not finite"):
        link.energy(x)
    with pytest.raises(ValueError, match=r"q\[2\] = nan is not finite"):
        link.mass_matrix(x[:4])


def test_nan_during_a_flexible_rollout_is_flagged_at_its_step() -> None:
    link = link3()
    res = fa.rollout(
        link,
        C.Callback(lambda t, x: np.where(np.arange(len(x))[:, None] == 1, np.nan, 0.0)),
        np.zeros((3, 8)),
        dt=1e-3,
        steps=5,
    )
    assert res.status.tolist() == ["ok", "non_finite", "ok"] and res.fail_step[1] == 0


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda m: fa.rollout(m, C.ZeroInput(), np.zeros((0, 8)), dt=1e-3, steps=5),
         ValueError, r"x0 must have shape \(8,\) or \(N >= 1, 8\), got \(0, 8\)"),
        (lambda m: fa.rollout([], C.ZeroInput(), np.zeros(8), dt=1e-3, steps=5),
         TypeError, "model must be a flexarm model or a non-empty list"),
        (lambda m: C.OpenLoop(np.zeros((0, 5, 1))), ValueError,
         r"open_loop\.u = shape \(0, 5, 1\) is invalid: expected shape \(N, T, nu\)"),
        (lambda m: fa.PlanarChain([]), ValueError, "links must be a non-empty list"),
        (lambda m: fa.FlexibleJointArm([fa.Link.rigid(1, 1)], []), ValueError,
         r"joints = 0 joints is invalid: expected one per link \(1\)"),
        (lambda m: m.deformed_shape(np.zeros(8), k=0), ValueError, "k = 0 is invalid"),
    ],
    ids=["x0", "models", "open_loop", "chain", "joints", "deformed_shape"],
)  # fmt: skip
def test_zero_size_inputs(call, exc, match) -> None:
    with pytest.raises(exc, match=match):
        call(link3())


def test_zero_modes_is_a_valid_rigid_link() -> None:
    # Zero modes is not an error: the link is rigid, nx = 2, and it rolls out.
    rigid = fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, modes=0)
    assert rigid.nx == 2
    res = fa.rollout(rigid, C.OpenLoop(np.ones((1, 1))), np.zeros(2), dt=1e-2, steps=100)
    assert res.ok.all()
    # J = 0.1 + 1/3: theta(1 s) = u t^2 / (2 J)
    assert res.x_final[0, 0] == pytest.approx(1.0 / (2 * (0.1 + 1.0 / 3.0)), rel=1e-12)


def test_mismatched_model_sizes() -> None:
    with pytest.raises(
        ValueError, match=r"model\[1\] \(flexible_link, nx=6, nu=1\) does not match"
    ):
        fa.rollout(
            [link3(), link3().replace(modes=2)], C.ZeroInput(), np.zeros((2, 8)), dt=1e-3, steps=5
        )
    with pytest.raises(ValueError, match=r"x0 must have shape \(8,\)"):
        fa.rollout(link3(), C.ZeroInput(), np.zeros(4), dt=1e-3, steps=5)
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        link3().mass_matrix(np.zeros(3))


@pytest.mark.parametrize(
    ("build", "exc", "match"),
    [
        (lambda: fa.FlexibleLink("1", 1.0, 10.0), TypeError,
         "length must be a number, got str '1'"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, modes=2.5), TypeError,
         "modes must be an integer >= 0, got float 2.5"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, modes=10**6), ValueError,
         "modes = 1000000 is invalid: expected at most 40"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia="x"), TypeError,
         "hub_inertia must be a number, got str 'x'"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, gravity="x"), TypeError,
         "gravity must be a 2-vector of numbers, got str 'x'"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, gravity=[0.0, "x"]), TypeError,
         r"gravity\[1\] must be a number, got str"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, damping_ratio="a"), TypeError,
         "damping_ratio must be a number or one number per mode, got str 'a'"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, damping_ratio=[0.1, "a", 0.1]), TypeError,
         r"damping_ratio\[1\] must be a number, got str"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, boundary=3), TypeError,
         "boundary must be a string: 'clamped_free', .*, got int 3"),
        (lambda: fa.FlexibleLink(1.0, 1.0, 10.0, boundary=None), TypeError,
         "boundary must be a string: 'clamped_free', .*, got NoneType"),
        (lambda: fa.FlexibleLink.from_modal("abc"), TypeError, "modal must be a mapping"),
        (lambda: fa.PlanarChain([1]), TypeError, r"links\[0\] must be a fa.Link, got int"),
        (lambda: fa.PlanarChain([fa.Link.rigid("x", 1.0)]), TypeError,
         r"links\[0\]\.mass must be a number, got str 'x'"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1, 1)], gravity=3.0), TypeError,
         "gravity must be a 2-vector of numbers, got float 3.0"),
        (lambda: fa.PlanarChain([fa.Link.rigid(1, 1)], actuated=3), TypeError,
         "actuated must be one bool per link, got int"),
        (lambda: fa.FlexibleJointArm([fa.Link.rigid(1, 1)], [1]), TypeError,
         r"joints\[0\] must be a fa.ElasticJoint, got int"),
        (lambda: fa.modal_parts(1.0, 1.0, 10.0, "two"), TypeError,
         "n_modes must be an integer >= 0, got str 'two'"),
    ],
)  # fmt: skip
def test_wrong_types_name_the_argument(build, exc, match) -> None:
    # Found by this file: gravity, damping_ratio and actuated of the wrong type used to raise
    # numpy's or Python's own message ("could not convert string to float", "'float' object
    # is not iterable") without the argument's name.
    with pytest.raises(exc, match=match):
        build()


# ---------------------------------------------------------------------------------------------
# Divergence: a bad rollout stops alone; the others are bit-identical to a batch without it.


def divergence_case(kind: str):
    # The linear link: with centrifugal stiffening the diverging runs make the mass matrix
    # indefinite before the state overflows, and stop as `model_error` instead.
    link = fa.FlexibleLink(
        1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, modes=3, centrifugal_stiffening=False
    )
    n, steps, dt = 100, 400, 1e-3
    rng = np.random.default_rng(6)
    x0 = rng.uniform(-0.1, 0.1, (n, link.nx))
    u = rng.normal(0.0, 0.5, (n, steps, 1))
    bad = np.arange(n) % 10 == 0
    models: fa.Model | list = link
    if kind == "torque":
        u[bad, 50:] = 1e9  # a huge open-loop torque from step 50 on
    else:
        # RK4 at an unstable step: every tenth link 1e4 times stiffer (omega_max dt ~ 30 > 2.83)
        models = [link.replace(flexural_rigidity=1e5) if b else link for b in bad]
    return models, x0, u, bad, dict(dt=dt, steps=steps, integrator="rk4")


@pytest.mark.parametrize("kind", ["torque", "unstable_step"])
def test_divergent_rollouts_leave_the_others_bit_identical(kind) -> None:
    models, x0, u, bad, run = divergence_case(kind)
    res = fa.rollout(models, C.OpenLoop(u), x0, **run)
    good_models = (
        models
        if isinstance(models, fa.Model)
        else [m for m, b in zip(models, bad, strict=True) if not b]
    )
    clean = fa.rollout(good_models, C.OpenLoop(u[~bad]), x0[~bad], **run)
    assert set(res.status[bad]) <= {"diverged", "non_finite"} and (res.fail_step[bad] > 0).all()
    survivors = int(res.ok.sum())
    assert survivors == 90 and res.ok[~bad].all()
    for key in ("x", "u", "x_final"):
        assert getattr(res, key)[~bad].tobytes() == getattr(clean, key).tobytes(), key
    assert clean.ok.all()


# ---------------------------------------------------------------------------------------------
# Determinism: thread counts 1 and 2 and repeated runs give the same bits.


def flexible_models() -> list[tuple[str, fa.Model, object]]:
    link = link3().replace(damping_ratio=0.01, gravity=9.81)
    chain = fa.PlanarChain(
        [fa.Link.flexible(1.0, 1.0, 20.0, modes=2, tip_mass=0.2), fa.Link.rigid(0.5, 0.6)],
        actuated=[True, True],
    )
    arm = fa.FlexibleJointArm.single_link(mass=1.0, length=1.0, motor_inertia=0.1, stiffness=50)
    return [
        ("flexible_link", link, C.JointPD(fa.references.quintic(0.0, 1.0, 0.5), 5.0, 1.0)),
        ("planar_chain", chain, C.JointPD([0.5, -0.3], 20.0, 3.0, gravity_compensation=True)),
        ("flexible_joint", arm, C.FlexibleJointBackstepping.from_model(arm, q1_ref=0.5)),
    ]


@pytest.mark.parametrize("integrator", ["rk4", "dopri5", "rosenbrock"])
@pytest.mark.parametrize("case", flexible_models(), ids=lambda c: c[0])
def test_flexible_rollouts_are_bit_identical_across_threads_and_runs(case, integrator) -> None:
    _, model, ctrl = case
    x0 = np.random.default_rng(1).uniform(-0.05, 0.05, (64, model.nx))
    run = dict(dt=1e-3, steps=500, integrator=integrator, record_every=10)
    runs = [fa.rollout(model, ctrl, x0, threads=t, **run) for t in (1, 2, 2, 1)]
    assert runs[0].ok.all()
    for other in runs[1:]:
        assert other.x.tobytes() == runs[0].x.tobytes()
        assert other.u.tobytes() == runs[0].u.tobytes()
        assert other.status.tolist() == runs[0].status.tolist()


# ---------------------------------------------------------------------------------------------
# Property tests over physically valid parameters.


@st.composite
def flexible_link_params(draw) -> dict:
    return dict(
        length=draw(st.floats(0.3, 2.0)),
        linear_density=draw(st.floats(0.2, 3.0)),
        flexural_rigidity=draw(st.floats(1.0, 50.0)),
        hub_inertia=draw(st.floats(0.0, 0.5)),
        tip_mass=draw(st.floats(0.0, 1.0)),
        tip_inertia=draw(st.floats(0.0, 0.01)),
        modes=draw(st.integers(1, 4)),
        boundary=draw(st.sampled_from(["clamped_free", "clamped_mass"])),
    )


@st.composite
def chain_links(draw) -> list[fa.Link]:
    links = []
    for i in range(draw(st.integers(1, 3))):
        options = dict(
            joint_inertia=draw(st.floats(0.0, 0.2)),
            tip_mass=draw(st.floats(0.0, 0.5)),
            actuated=i == 0 or draw(st.booleans()),
        )
        if draw(st.booleans()):
            length = draw(st.floats(0.3, 1.5))
            links.append(
                fa.Link.flexible(
                    length,
                    draw(st.floats(0.2, 3.0)),
                    draw(st.floats(2.0, 50.0)),
                    modes=draw(st.integers(1, 3)),
                    **options,
                )  # fmt: skip
            )
        else:
            mass, length = draw(st.floats(0.1, 3.0)), draw(st.floats(0.3, 1.5))
            com = draw(st.floats(0.1, 0.9)) * length
            links.append(fa.Link.rigid(mass, length, com, mass * length**2 / 12, **options))
    return links


@PROPERTY
@given(flexible_link_params(), st.lists(st.floats(-3, 3), min_size=5, max_size=5))
def test_flexible_link_mass_matrix_is_spd(params, q) -> None:
    # The linear link and the second-order link (the stiffened linear model is not a sum of
    # squares: with a small hub inertia it is indefinite at these deflections).
    link = fa.FlexibleLink(**params, centrifugal_stiffening=False)
    # Deflections up to 5 % of the length per mode (the small-deflection range of the model).
    q = np.array([q[0], *(0.05 / 3 * params["length"] * np.array(q[1:]))])[: link.nq]
    q = np.pad(q, (0, link.nq - len(q)))
    m = link.mass_matrix(q)
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0
    m = fa.FlexibleLink(**params, second_order=True).mass_matrix(q)
    assert np.allclose(m, m.T, rtol=0, atol=1e-14 * np.abs(m).max())
    assert np.linalg.eigvalsh(m).min() > 0


@PROPERTY
@given(chain_links(), st.data())
def test_planar_chain_mass_matrix_is_spd(links, data) -> None:
    chain = fa.PlanarChain(links)
    q = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=chain.nq, max_size=chain.nq)))
    q[chain.n_joints :] *= 0.02  # modal coordinates: small deflections (m)
    m = chain.mass_matrix(q)
    assert np.allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
    assert np.linalg.eigvalsh(m).min() > 0


def energy_drift(model: fa.Model, x0: np.ndarray, seconds: float) -> tuple[float, float]:
    # Dormand-Prince 5(4) at rtol 1e-10, atol 1e-12, no input, damping or friction, for 1 s.
    # Tolerance in the tests: 1e-6 of the energy scale (kinetic energy plus the range of the
    # gravitational potential, + 1 mJ); the measured drift is ~1e-7 of it at worst.
    res = fa.rollout(
        model, C.ZeroInput(), x0, dt=1e-2, steps=round(seconds / 1e-2), integrator="dopri5",
        rtol=1e-10, atol=1e-12, record_every=0,
    )  # fmt: skip
    assert res.ok.all()
    e0, e1 = sum(model.energy(x0)), sum(model.energy(res.x_final[0]))
    return abs(e1 - e0), e0


@PROPERTY
@given(flexible_link_params(), st.floats(0.0, 9.81), st.lists(st.floats(-1, 1), min_size=3))
def test_flexible_link_conserves_energy(params, g, r) -> None:
    # The linear link (see the SPD test above; the second-order link's energy is tested in
    # crates/flexcore/tests/flexcore/second_order.rs).
    link = fa.FlexibleLink(**params, gravity=g, centrifugal_stiffening=False)
    x0 = np.zeros(link.nx)
    x0[0], x0[link.nq] = r[0], 2.0 * r[1]  # hub angle and rate
    x0[1] = 0.01 * params["length"] * r[2]  # first-mode deflection
    drift, _ = energy_drift(link, x0, 1.0)
    # Scale: the kinetic and elastic energy in play plus the gravity range 2 g (S + m_p L).
    scale = (
        abs(sum(link.energy(x0)))
        + 2
        * g
        * (params["linear_density"] * params["length"] + params["tip_mass"])
        * params["length"]
        + 1e-3
    )
    assert drift <= 1e-6 * scale, (drift, scale)


@PROPERTY
@given(chain_links(), st.floats(0.0, 9.81), st.integers(0, 2**32 - 1))
def test_planar_chain_conserves_energy(links, g, seed) -> None:
    chain = fa.PlanarChain(links, gravity=(0.0, -g))
    rng = np.random.default_rng(seed)
    x0 = np.zeros(chain.nx)
    x0[: chain.n_joints] = rng.uniform(-1, 1, chain.n_joints)
    x0[chain.nq : chain.nq + chain.n_joints] = rng.uniform(-1, 1, chain.n_joints)
    x0[chain.n_joints : chain.nq] = rng.uniform(-0.005, 0.005, chain.nq - chain.n_joints)
    drift, _ = energy_drift(chain, x0, 1.0)
    total_mass = sum(
        (link.mass if link.body == "rigid" else link.linear_density * link.length) + link.tip_mass
        for link in links
    )
    reach = sum(link.length for link in links)
    scale = abs(chain.energy(x0)[0]) + 2 * g * total_mass * reach + 1e-3
    assert drift <= 1e-6 * scale, (drift, scale)


@settings(PROPERTY, max_examples=10)
@given(
    st.floats(0.5, 1.5), st.floats(0.5, 2.0), st.floats(0.0, 0.3), st.floats(-1.0, 1.0),
)  # fmt: skip
def test_rigid_limit_of_a_stiff_flexible_chain(length, rho, tip, theta0) -> None:
    # One flexible link with EI -> infinity approaches the rigid link of the same mass
    # distribution (m = rho L, com L/2, I_c = m L^2 / 12) swinging under gravity. The error in
    # the joint angle after 1 s falls like 1/EI (quasi-static deflection ~ rho g L^3 / EI).
    # The stiff links run on `rosenbrock` at 1 ms (their modes, up to ~1e4 rad/s, are not
    # resolved: it damps them and keeps the slow motion to third order); the rigid reference
    # on `dopri5` at rtol 1e-11.
    m = rho * length
    rigid = fa.PlanarChain([fa.Link.rigid(m, length, length / 2, m * length**2 / 12, tip_mass=tip)])
    x0r = np.array([theta0, 0.0])
    ref = fa.rollout(rigid, C.ZeroInput(), x0r, dt=1e-3, steps=1000, integrator="dopri5",
                     rtol=1e-11, atol=1e-13, record_every=0).x_final[0, 0]  # fmt: skip
    errors = []
    for factor in (1e3, 1e5):
        ei = factor * (rho + tip) * 9.81 * length**3
        flex = fa.PlanarChain([fa.Link.flexible(length, rho, ei, modes=2, tip_mass=tip)])
        x0 = np.zeros(flex.nx)
        x0[0] = theta0
        res = fa.rollout(flex, C.ZeroInput(), x0, dt=1e-3, steps=1000, integrator="rosenbrock",
                         record_every=0)  # fmt: skip
        assert res.ok.all()
        errors.append(abs(res.x_final[0, 0] - ref))
    assert errors[1] < 1e-4 * (abs(theta0) + 0.01), errors
    assert errors[1] < 0.1 * errors[0] + 1e-8, errors


@PROPERTY
@given(flexible_link_params(), st.floats(-2.0, 2.0))
def test_rigid_limit_of_the_flexible_link_hub(params, torque) -> None:
    # Horizontal link, constant hub torque u from rest: the rigid body turns by
    # u t^2 / (2 J_T), J_T = J_h + rho L^3 / 3 + m_p L^2 + J_p. With EI 1e6 times the value
    # that makes the first mode's period (beam and payload, sqrt(m L^3 / EI)) comparable to
    # the 0.5 s motion, the hub follows the rigid body to 1e-5 (relative).
    mass = params["linear_density"] * params["length"] + params["tip_mass"]
    p = dict(params, flexural_rigidity=1e6 * mass * params["length"] ** 3)
    link = fa.FlexibleLink(**p)
    rho, length = p["linear_density"], p["length"]
    j_total = p["hub_inertia"] + rho * length**3 / 3 + p["tip_mass"] * length**2 + p["tip_inertia"]
    res = fa.rollout(link, C.OpenLoop(np.full((1, 1), torque)), np.zeros(link.nx), dt=1e-3,
                     steps=500, integrator="rosenbrock", record_every=0)  # fmt: skip
    assert res.ok.all()
    expected = torque * 0.5**2 / (2 * j_total)
    assert abs(res.x_final[0, 0] - expected) <= 1e-5 * (abs(expected) + 1e-3)


@PROPERTY
@given(flexible_link_params(), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_flexible_batch_equals_rollouts_one_by_one(params, n, seed) -> None:
    rng = np.random.default_rng(seed)
    models = [fa.FlexibleLink(**(params | {"tip_mass": m})) for m in rng.uniform(0, 1, n)]
    x0 = rng.uniform(-0.05, 0.05, (n, models[0].nx))
    u = rng.normal(0, 1, (n, 50, 1))
    batch = fa.rollout(models, C.OpenLoop(u), x0, dt=1e-3, steps=50)
    for i in range(n):
        one = fa.rollout(models[i], C.OpenLoop(u[i : i + 1]), x0[i], dt=1e-3, steps=50)
        assert one.x.tobytes() == batch.x[i : i + 1].tobytes()
        assert one.status[0] == batch.status[i]


# ---------------------------------------------------------------------------------------------
# Fuzzing every model constructor: only ValueError / TypeError may come out; whatever is
# accepted rolls out 20 steps without raising (statuses may flag trouble).

wild_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 1.0, 0.5, 10.0, math.nan, math.inf]),
)
wild_values = st.one_of(
    wild_floats, st.integers(-5, 50), st.none(), st.text(max_size=3), st.booleans(),
    st.lists(wild_floats, max_size=4), st.just(np.zeros((2, 2))), st.just({"a": 1}),
)  # fmt: skip
DOCUMENTED = (ValueError, TypeError)


def mostly(valid, wild=wild_values):
    """`valid` three times in four, else a wild value (keeps the accept path exercised)."""
    return st.integers(0, 3).flatmap(lambda i: wild if i == 0 else valid)


FUZZ_COUNT: dict[str, int] = {}


def accepted_rolls_out(model: fa.Model) -> None:
    assert isinstance(model, fa.Model)
    x0 = np.zeros(model.nx)
    x0[: model.n_joints] = 0.1
    for ctrl in (C.ZeroInput(), C.OpenLoop(np.full((1, model.nu), 1.0)) if model.nu else None):
        if ctrl is None:
            continue
        res = fa.rollout(model, ctrl, x0, dt=1e-3, steps=20)
        assert res.status[0] in fa.STATUS_NAMES
        assert_status_matches_records(res, 20)


def fuzz(name: str, build) -> None:
    FUZZ_COUNT[name] = FUZZ_COUNT.get(name, 0) + 1
    try:
        model = build()
    except DOCUMENTED:
        return
    FUZZ_COUNT[name + " accepted"] = FUZZ_COUNT.get(name + " accepted", 0) + 1
    accepted_rolls_out(model)


LINK_FIELDS = ["length", "linear_density", "flexural_rigidity", "hub_inertia", "tip_mass",
               "tip_inertia", "modes", "damping_ratio", "gravity", "boundary",
               "centrifugal_stiffening", "hub_friction"]  # fmt: skip
VALID_LINK = dict(length=1.0, linear_density=1.0, flexural_rigidity=10.0, hub_inertia=0.1)


@FUZZ
@given(st.dictionaries(st.sampled_from(LINK_FIELDS), wild_values, max_size=5))
@example({"modes": 40, "flexural_rigidity": 1e300})
@example({"modes": 40, "length": 1e-300})
def test_fuzz_flexible_link(changes) -> None:
    fuzz("FlexibleLink", lambda: fa.FlexibleLink(**(VALID_LINK | changes)))


RIGID_FIELDS = ["mass", "length", "com", "inertia", "joint_inertia", "tip_mass", "tip_inertia",
                "joint_friction", "actuated"]  # fmt: skip
FLEX_FIELDS = ["length", "linear_density", "flexural_rigidity", "modes", "boundary",
               "damping_ratio", "joint_inertia", "tip_mass", "tip_inertia", "joint_friction",
               "actuated"]  # fmt: skip


@st.composite
def wild_link(draw):
    if draw(st.booleans()):
        kw = dict(mass=1.0, length=1.0) | draw(
            st.dictionaries(st.sampled_from(RIGID_FIELDS), wild_values, max_size=3)
        )
        return lambda: fa.Link.rigid(**kw)
    kw = dict(length=1.0, linear_density=1.0, flexural_rigidity=10.0) | draw(
        st.dictionaries(st.sampled_from(FLEX_FIELDS), wild_values, max_size=3)
    )
    return lambda: fa.Link.flexible(**kw)


@FUZZ
@given(
    st.lists(wild_link(), min_size=0, max_size=3),
    st.one_of(st.just((0.0, -9.81)), wild_values),
    st.one_of(st.none(), wild_values, st.lists(st.booleans(), max_size=3)),
)
@example([lambda: fa.Link.rigid(1.0, 1e300)], (0.0, -9.81), None)  # was OverflowError
def test_fuzz_planar_chain(links, gravity, actuated) -> None:
    def build():
        return fa.PlanarChain([make() for make in links], gravity=gravity, actuated=actuated)

    fuzz("PlanarChain", build)


@st.composite
def wild_arm(draw):
    n = draw(st.integers(1, 2))
    links = [
        draw(wild_link()) if draw(st.integers(0, 3)) == 0 else (lambda: fa.Link.rigid(1.0, 1.0))
        for _ in range(n)
    ]
    joints = [
        draw(st.dictionaries(
            st.sampled_from(["motor_inertia", "stiffness", "damping", "motor_friction"]),
            wild_values, max_size=2,
        )) if draw(st.integers(0, 2)) == 0 else {}
        for _ in range(draw(mostly(st.just(n), st.integers(0, 3))))
    ]  # fmt: skip
    return links, joints


@FUZZ
@given(wild_arm(), mostly(st.just((0.0, -9.81))))
def test_fuzz_flexible_joint_arm(arm, gravity) -> None:
    links, joints = arm

    def build():
        js = [fa.ElasticJoint(**(dict(motor_inertia=0.1, stiffness=50.0) | j)) for j in joints]
        return fa.FlexibleJointArm([make() for make in links], js, gravity=gravity)

    fuzz("FlexibleJointArm", build)


@FUZZ
@given(
    mostly(st.floats(0.1, 10.0), wild_floats), mostly(st.floats(0.1, 10.0), wild_floats),
    mostly(st.floats(0.1, 1e4), wild_floats), mostly(st.integers(0, 45)),
    mostly(st.sampled_from(["clamped_free", "clamped_mass"])),
    mostly(st.just(0.0)), mostly(st.floats(0.0, 10.0), wild_floats),
    mostly(st.floats(0.0, 1.0), wild_floats),
)  # fmt: skip
def test_fuzz_modal_parts(length, rho, ei, modes, boundary, zeta, tip_mass, tip_inertia) -> None:
    FUZZ_COUNT["modal_parts"] = FUZZ_COUNT.get("modal_parts", 0) + 1
    try:
        parts = fa.modal_parts(length, rho, ei, modes, boundary=boundary, damping_ratio=zeta,
                               tip_mass=tip_mass, tip_inertia=tip_inertia)  # fmt: skip
    except DOCUMENTED:
        return
    FUZZ_COUNT["modal_parts accepted"] = FUZZ_COUNT.get("modal_parts accepted", 0) + 1
    # Whatever comes out is a valid description of a link.
    accepted_rolls_out(fa.FlexibleLink.from_modal(parts, hub_inertia=0.1))


BASE_PARTS = fa.modal_parts(1.0, 1.0, 10.0, 3, tip_mass=0.1)


@st.composite
def mutated_parts(draw) -> dict:
    parts = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in BASE_PARTS.items()}
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(sorted(parts)))
        value = parts.get(key, 1.0)
        op = draw(st.sampled_from(["nan", "inf", "scale", "shape", "transpose", "asymmetric",
                                   "drop", "replace", "unknown", "negate"]))  # fmt: skip
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):  # an earlier "replace" put a non-number here
            arr = np.array(1.0)
        if op in ("nan", "inf") and arr.size:
            flat = arr.reshape(-1).copy()
            flat[draw(st.integers(0, flat.size - 1))] = math.nan if op == "nan" else math.inf
            parts[key] = flat.reshape(arr.shape) if arr.ndim else float(flat[0])
        elif op == "scale":
            parts[key] = arr * draw(st.sampled_from([0.0, -1.0, 1e-9, 1e9, 50.0]))
        elif op == "shape" and arr.ndim:
            parts[key] = arr.reshape(-1)[: max(arr.size - 1, 0)]
        elif op == "transpose" and arr.ndim == 2:
            parts[key] = arr.T.copy()
        elif op == "asymmetric" and arr.ndim == 2 and arr.size > 1:
            arr = arr.copy()
            arr[0, -1] += 1.0
            parts[key] = arr
        elif op == "drop":
            parts.pop(key, None)
        elif op == "replace":
            parts[key] = draw(wild_values)
        elif op == "unknown":
            parts[draw(st.sampled_from(["zzz", "Length", "modes"]))] = 1.0
        elif op == "negate":
            parts[key] = -arr
    return parts


@FUZZ
@given(mutated_parts(), st.sampled_from(["FlexibleLink", "Link"]))
@example({**BASE_PARTS, "modal_first_moment": BASE_PARTS["modal_first_moment"] * 50.0}, "Link")
def test_fuzz_from_modal(parts, target) -> None:
    def build():
        if target == "Link":
            return fa.PlanarChain([fa.Link.from_modal(parts, tip_mass=0.1)])
        return fa.FlexibleLink.from_modal(parts, hub_inertia=0.1, tip_mass=0.1)

    fuzz(f"from_modal({target})", build)


def test_summary_mode_memory_of_a_large_flexible_batch() -> None:
    # 200 000 flexible-link rollouts (nx = 8) in summary mode: x0 and x_final are 12.8 MB each;
    # recording 100 steps would need 200000 * 101 * 9 * 8 B = 1.45 GB. Peak RSS growth of the
    # child over its pre-rollout baseline stays under 150 MB.
    code = textwrap.dedent(
        """
        import resource, numpy as np, flexarm as fa
        link = fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, modes=3)
        x0 = np.zeros((200_000, link.nx)); x0[:, 0] = 0.1
        ctrl = fa.controllers.JointPD(0.5, 5.0, 1.0)
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        res = fa.rollout(link, ctrl, x0, dt=1e-3, steps=100, record_every=0)
        assert res.ok.all() and res.x.shape == (200_000, 0, 8)
        print(base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    base, peak = (int(v) for v in out.stdout.split())
    assert peak - base < 150 * 1024, f"peak RSS grew by {(peak - base) / 1024:.0f} MiB"


def test_fuzzing_had_accepted_cases() -> None:
    # Runs after the fuzz tests of this file (pytest keeps file order): the counters show the
    # fuzzing reached past validation for every target, not only into refusals.
    assert_fuzz_accepted(FUZZ_COUNT)
