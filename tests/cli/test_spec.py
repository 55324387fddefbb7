"""The spec layer in process (fast): defaults, kinds, sweeps, registries. The command-line
behaviour itself is tested through subprocesses in the other files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import CHAIN, FLEX, SMALL

import flexarm as fa
from flexarm.cli import spec as sp

tomllib = sp.tomllib


def load(text: str) -> sp.Resolved:
    return sp.resolve(sp.validate(tomllib.loads(text)))


def with_section(text: str, section: str, body: str) -> str:
    """Replaces `[section]` (up to the next section) by `body`."""
    out, skip = [], False
    for line in text.splitlines():
        if line.startswith("["):
            skip = line.strip() == f"[{section}]"
            if skip:
                out.append(body.strip())
                continue
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def test_defaults_are_filled_in():
    r = load(SMALL)
    sim = r.spec["simulation"]
    assert sim["integrator"] == "rk4" and sim["control_every"] == 1 and sim["rtol"] == 1e-8
    assert r.spec["metrics"] == {"angle_tol": 0.05, "velocity_tol": 0.1, "settle_band": 0.02,
                                 "tip_window": 0.2, "tip_deflection_tol": 0.005,
                                 "tip_rate_tol": 0.05}  # fmt: skip
    assert r.spec["output"]["chunk"] == 1024
    np.testing.assert_array_equal(r.target, fa.Acrobot.seed().upright())
    assert r.metadata["controller"]["wrap_angles"] is True


def test_duration_becomes_steps_and_must_be_a_multiple_of_dt():
    text = SMALL.replace("steps = 500", "duration = 1.0")
    assert load(text).rollout_kwargs["steps"] == 500
    with pytest.raises(sp.SpecError, match="whole number of dt"):
        load(SMALL.replace("steps = 500", "duration = 1.0001"))
    with pytest.raises(sp.SpecError, match="divisor of steps"):
        load(SMALL.replace("record_every = 5", "record_every = 7"))


def test_explicit_parameters_override_the_preset():
    r = load(SMALL.replace('preset = "acrobot.seed"', 'preset = "acrobot.seed"\nm2 = 4.5'))
    assert r.metadata["model"]["params"]["m2"] == 4.5
    assert r.metadata["model"]["params"]["l2"] == 1.0  # from the preset
    text = SMALL.replace('preset = "acrobot.seed"', 'kind = "two_link"\nactuated = [true, true]')
    with pytest.raises(sp.SpecError, match="'controller.lqr.R': expected a diagonal of 2"):
        load(text)
    r = load(text.replace("R = [1.0]", "R = [1.0, 2.0]"))
    assert r.model.nu == 2 and np.shape(r.metadata["controller"]["K"]) == (2, 4)
    with pytest.raises(
        sp.SpecError,
        match="'model.preset': preset 'acrobot.seed' is for the acrobot model, but kind =",
    ):
        load(SMALL.replace('preset = "acrobot.seed"', 'preset = "acrobot.seed"\nkind = "pendubot"'))


def test_preset_may_be_split_into_kind_and_name():
    a = load(SMALL.replace('preset = "acrobot.seed"', 'kind = "acrobot"\npreset = "spong1995"'))
    b = load(SMALL.replace('preset = "acrobot.seed"', 'preset = "acrobot.spong1995"'))
    assert a.metadata["model"] == b.metadata["model"]


def test_given_gain_and_open_loop():
    ctrl = '[controller]\nkind = "state_feedback"\nK = [[-200.0, -60.0, -40.0, -20.0]]\n'
    r = load(with_section(SMALL, "controller", ctrl))
    assert r.metadata["controller"]["K"] == [[-200.0, -60.0, -40.0, -20.0]]
    with pytest.raises(sp.SpecError, match="'controller.K': expected a 1x4 gain"):
        load(with_section(SMALL, "controller", ctrl.replace(", -20.0", "")))
    both = ctrl + "lqr = { Q = [1, 1, 1, 1], R = [1] }\n"
    with pytest.raises(sp.SpecError, match="exactly one of 'K'"):
        load(with_section(SMALL, "controller", both))
    r = load(with_section(SMALL, "controller", '[controller]\nkind = "open_loop"\nu = [1.0, -1.0]'))
    assert isinstance(r.controller, fa.controllers.OpenLoop) and r.controller.u.shape == (1, 2, 1)


def test_grid_is_the_product_of_its_axes():
    axes = "dtheta1 = { offset = [-1, 1], n = 3 }, theta1 = { offset = [0, 0.5], n = 2 }"
    init = '[initial]\nkind = "grid"\ncenter = "hanging"\naxes = { ' + axes + " }"
    r = load(with_section(SMALL, "initial", init))
    # State order decides the nesting: theta1 (index 0) outer, dtheta1 (index 2) inner.
    assert r.x0.tolist() == [[0, 0, -1, 0], [0, 0, 0, 0], [0, 0, 1, 0],
                             [0.5, 0, -1, 0], [0.5, 0, 0, 0], [0.5, 0, 1, 0]]  # fmt: skip
    with pytest.raises(sp.SpecError, match="'initial.axes.omega': unknown key"):
        load(with_section(SMALL, "initial", init.replace("dtheta1 =", "omega =")))


def test_sweeps_product_and_zip():
    sweep = '[sweep]\nparameter = "l2"\nvalues = [0.8, 1.2]\n'
    r = load(SMALL + sweep)
    assert r.n == 16 and r.sweep_values.tolist() == [0.8] * 8 + [1.2] * 8
    assert [m.params.l2 for m in r.models] == [0.8] * 8 + [1.2] * 8
    np.testing.assert_array_equal(r.x0[:8], r.x0[8:])
    zipped = ('[sweep]\nparameter = "m1"\nkind = "normal"\nmean = 8.0\nstd = 0.5\nn = 8\n'
              'seed = 2\ncombine = "zip"\n')  # fmt: skip
    r = load(SMALL + zipped)
    expect = 8.0 + 0.5 * np.random.default_rng(2).standard_normal(8)
    assert r.n == 8 and np.array_equal(r.sweep_values, expect)
    with pytest.raises(sp.SpecError, match="zip needs as many values"):
        load(SMALL + zipped.replace("n = 8", "n = 5"))
    with pytest.raises(sp.SpecError, match="value 0 of m1 .* out of range"):
        load(SMALL + zipped.replace("mean = 8.0", "mean = -8.0"))


def test_registries_list_accepted_keys():
    assert set(sp.MODELS) == {"acrobot", "pendubot", "two_link", "flexible_link", "planar_chain",
                              "flexible_joint_arm"}  # fmt: skip
    assert "centrifugal_stiffening" in sp.MODELS["flexible_link"].params
    assert {"zero", "open_loop", "state_feedback", "joint_pd", "computed_torque",
            "joint_pd_strain", "swing_up", "collocated_pfl"} <= set(sp.CONTROLLERS)  # fmt: skip
    assert (
        "actuated" in sp.MODELS["two_link"].params and "actuated" not in sp.MODELS["acrobot"].params
    )
    # Every kind with a preset rebuilds from its resolved parameters (planar_chain has none).
    for entry in (e for e in sp.MODELS.values() if e.presets):
        model = next(iter(entry.presets.values()))()
        again = entry.build(**entry.resolved(model))
        x = np.linspace(0.3, -0.4, model.nx)
        assert np.array_equal(model.forward_dynamics(x), again.forward_dynamics(x))


def test_error_values_are_shown_as_toml():
    with pytest.raises(sp.SpecError) as info:
        load(SMALL.replace("n = 8", "n = true"))
    assert str(info.value) == "key 'initial.n': expected an integer >= 1, got true (a boolean)"
    with pytest.raises(sp.SpecError) as info:
        load(SMALL.replace("dt = 0.002", "dt = nan"))
    assert str(info.value) == "key 'simulation.dt': expected a number > 0, got nan"
    assert math.isnan(tomllib.loads("a = nan")["a"])


def test_time_varying_reference_and_shaper():
    """A shaped quintic: the controller's reference is the library's, the target its end."""
    r = load(FLEX)
    ref = r.metadata["controller"]["reference"]
    assert ref["shaper"] == {"kind": "zv", "omega_n": 8.93, "zeta": 0.05}
    expect = fa.references.quintic([0.0], [1.0], 0.2).shaped(fa.controllers.ZVShaper(8.93, 0.05))
    t = np.linspace(0.0, 1.0, 101)
    got = sp.reference_from_resolved(ref).eval(t)
    for a, b in zip(got, expect.eval(t), strict=True):
        np.testing.assert_array_equal(a, b)
    assert r.target.tolist() == [1.0] + [0.0] * 7
    # Other kinds: step (target: after), sinusoid (target: the offset), zvd shaper.
    body = (
        '[reference]\nkind = "step"\nbefore = [0.0]\nafter = [0.4]\nt_step = 0.1\n'
        'shaper = {kind = "zvd", omega_n = 9.0}'
    )
    step = with_section(FLEX, "reference", body)
    r = load(step)
    assert r.target[0] == 0.4 and r.metadata["controller"]["reference"]["shaper"]["zeta"] == 0.0
    sine = with_section(FLEX, "reference", '[reference]\nkind = "sinusoid"\namplitude = [0.2]\n'
                        "omega = 3.0\noffset = [0.1]")  # fmt: skip
    r = load(sine)
    assert r.target[0] == 0.1
    q, _, _ = sp.reference_from_resolved(r.metadata["controller"]["reference"]).eval(0.5)
    assert q[0] == pytest.approx(0.1 + 0.2 * math.sin(1.5), abs=1e-15)


def test_computed_gains():
    """natural_frequency w, damping_ratio z: computed torque kp = w^2, kd = 2 z w; joint PD
    the same times the diagonal of M at the target."""
    r = load(FLEX.replace("kp = 400.0\nkd = 40.0", "natural_frequency = 20.0\ndamping_ratio = 0.5"))
    assert r.metadata["controller"]["kp"] == [400.0] and r.metadata["controller"]["kd"] == [20.0]
    r = load(CHAIN)
    m = r.model.mass_matrix(r.target[: r.model.nq])
    np.testing.assert_allclose(r.metadata["controller"]["kp"], 25.0 * np.diag(m)[:2], rtol=1e-15)
    np.testing.assert_allclose(r.metadata["controller"]["kd"], 10.0 * np.diag(m)[:2], rtol=1e-15)


def test_planar_chain_round_trip():
    """`build(**resolved(model))` rebuilds the chain; rigid defaults (com, inertia) filled in."""
    r = load(CHAIN)
    entry = sp.MODELS["planar_chain"]
    params = r.metadata["model"]["params"]
    assert params["links"][1]["com"] == 0.3 and params["links"][1]["inertia"] == 0.5 * 0.36 / 12
    again = entry.build(**params)
    x = np.linspace(-0.3, 0.4, r.model.nx)
    assert np.array_equal(r.model.forward_dynamics(x), again.forward_dynamics(x))
    geo = r.metadata["model"]["geometry"]["links"]
    assert [g["kind"] for g in geo] == ["flexible", "rigid"] and geo[0]["modes"] == 2


def test_swing_up_defaults_are_the_library_defaults():
    ctrl = '[controller]\nkind = "swing_up"\n'
    text = with_section(SMALL, "controller", ctrl)
    text = text.replace('preset = "acrobot.seed"', 'preset = "acrobot.spong1995"')
    r = load(text)
    c = r.metadata["controller"]
    assert (c["k1"], c["k2"], c["k3"], c["u_max"], c["level"]) == (20.0, 5.0, 10.0, 20.0, 600.0)
    lib = fa.controllers.swing_up_and_balance(fa.Acrobot.spong1995())
    assert np.array_equal(np.array(c["K"]), lib.K)


def test_scalar_torque_limit_on_a_two_input_arm():
    """`u_max = 50` on a fully actuated arm limits both inputs (stored as given)."""
    text = SMALL.replace('preset = "acrobot.seed"', 'kind = "two_link"\nactuated = [true, true]')
    text = text.replace("R = [1.0]", "R = [1.0, 1.0]").replace(
        'equilibrium = "upright"', 'equilibrium = "upright"\nu_max = 50.0'
    )
    r = load(text)
    assert r.metadata["controller"]["u_max"] == 50.0
    x0 = r.x0.copy()
    x0[:, 2:] = 20.0  # fast: the limit binds on both inputs
    res = fa.rollout(r.model, r.controller, x0, dt=0.002, steps=5)
    assert np.abs(res.u).max() == 50.0 and (np.abs(res.u[:, 0]) == 50.0).all()


def test_flexible_joint_arm_spec_builds_the_library_model():
    """`kind = "flexible_joint_arm"` with rigid `[[model.links]]` and `[[model.joints]]`
    (keys from the Rust schema) builds `fa.FlexibleJointArm.single_link`'s model bit for bit,
    rebuilds from its resolved parameters, and refuses a flexible link and unknown keys."""
    text = """
[model]
kind = "flexible_joint_arm"
[[model.links]]
kind = "rigid"
mass = 1.0
length = 0.5
[[model.joints]]
motor_inertia = 0.02
stiffness = 50.0
damping = 0.1
[reference]
state = [0.0, 0.0, 0.0, 0.0]
[controller]
kind = "zero"
[simulation]
dt = 0.01
steps = 10
[initial]
kind = "list"
states = [[0.2, 0.1, 0.0, 0.0]]
"""
    r = load(text)
    lib = fa.FlexibleJointArm.single_link(1.0, 0.5, 0.02, 50.0, damping=0.1)
    x = np.array([0.3, -0.2, 0.5, 0.1])
    assert np.array_equal(r.model.forward_dynamics(x), lib.forward_dynamics(x))
    entry = sp.MODELS["flexible_joint_arm"]
    again = entry.build(**r.metadata["model"]["params"])
    assert np.array_equal(again.forward_dynamics(x), lib.forward_dynamics(x))
    with pytest.raises(sp.SpecError, match=r"model.links\[0\].kind"):
        load(
            text.replace(
                'kind = "rigid"', 'kind = "flexible"\nlinear_density = 1.0\nflexural_rigidity = 1.0'
            ).replace("mass = 1.0\n", "")
        )
    with pytest.raises(sp.SpecError, match=r"model.joints\[0\].stiffnes.*did you mean"):
        load(text.replace("stiffness = 50.0", "stiffnes = 50.0"))
