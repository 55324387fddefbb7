"""Models, controllers, references and shapers survive pickling (what a Dask task ships):
the unpickled objects rebuild their native twins from the same numbers, so a rollout with them
equals the original's bit for bit, for every model kind and controller family."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

import flexarm as fa
from flexarm.cli.spec import load

C = fa.controllers
R = fa.references
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def roundtrip(obj):
    return pickle.loads(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))


def same(a, b) -> bool:
    """Equal bit for bit, through nested dicts, lists and arrays."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return type(a) is type(b) and a == b


def assert_same_rollouts(model, controller, x0, **kw):
    kw = {"dt": 1e-3, "steps": 200, "record_every": 10, **kw}
    a = fa.rollout(model, controller, x0, **kw)
    b = fa.rollout(roundtrip(model), roundtrip(controller), x0, **kw)
    for name in ("x", "u", "x_final", "fail_step", "y"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert list(a.status) == list(b.status)
    return a


def _models():
    link = fa.Link.flexible(1.0, 1.0, 10.0, modes=2, joint_inertia=0.1)
    modal = fa.modal_parts(1.0, 1.0, 10.0, 2, boundary="clamped_mass", tip_mass=0.1)
    return {
        "acrobot": fa.Acrobot.seed(m2=7.5),
        "pendubot": fa.Pendubot.spong1995(),
        "two_link": fa.TwoLinkArm.seed(actuated=(True, True)),
        "flexible_link": fa.FlexibleLink.classic(tip_mass=0.3),
        "flexible_link_modal": fa.FlexibleLink.from_modal(modal, hub_inertia=0.1),
        "planar_chain": fa.PlanarChain([fa.Link.rigid(1.0, 0.5), link]),
        "flexible_joint": fa.FlexibleJointArm.single_link(
            mass=1.0, length=1.0, com=1.0, inertia=0.0, motor_inertia=0.1, stiffness=50.0
        ),
    }


@pytest.mark.parametrize("name", list(_models()))
def test_model_pickles_as_kind_and_parameters(name):
    model = _models()[name]
    copy = roundtrip(model)
    assert type(copy) is type(model) and copy.kind == model.kind
    assert same(copy.parameters(), model.parameters())
    assert repr(copy) == repr(model)
    x0 = np.zeros(model.nx)
    x0[0] = 0.4
    u = np.full(model.nu, 0.3)
    assert copy.forward_dynamics(x0, u).tobytes() == model.forward_dynamics(x0, u).tobytes()
    assert_same_rollouts(model, C.OpenLoop(u[None, :]), x0)


def test_controllers_of_every_family_give_identical_rollouts():
    acro = fa.Acrobot.seed()
    up = acro.upright()
    K = fa.lqr(acro, up)
    x0 = up + np.array([[0.05, -0.03, 0.0, 0.1], [-0.02, 0.04, 0.1, 0.0]])
    lqr = C.StateFeedback(K, x_ref=up, u_max=20.0)
    sw = C.Switching(C.EnergySwingUp(), lqr, C.ball(up, [0.2, 0.2, 1.0, 1.0]))
    sys_ = fa.linearize(acro, up, outputs=["joint"])
    obs = C.LuenbergerObserver.from_statespace(
        sys_, acro, K, poles=[-20.0, -21.0, -22.0, -23.0], period=1e-3, x_op=up,
        noise_std=1e-3, seed=4,
    )  # fmt: skip
    for ctrl in (lqr, C.Saturated(lqr, u_max=2.0), sw, obs,
                 C.SeedBackstepping(1.0, 1.0, 10.0, 10.0),
                 C.NonCollocatedPFL(np.pi, 50.0, 14.0, det_min=1e-6),
                 C.CollocatedPFL(R.sinusoid(0.8, 2.0, offset=0.1), 25.0, 10.0)):  # fmt: skip
        assert_same_rollouts(acro, ctrl, x0, outputs=["tip_position"])

    arm = fa.TwoLinkArm.seed(actuated=(True, True))
    shaped = R.quintic([0.3, -0.2], [1.5, 0.8], duration=0.1).shaped(C.ZVShaper(30.0, 0.05))
    knots = R.piecewise_linear([0.0, 0.1, 0.2], [[0.0, 0.0], [0.5, 0.2], [0.6, 0.1]])
    for ref in (shaped, knots, R.step([0.0, 0.0], [0.4, 0.1], t_step=0.05)):
        assert_same_rollouts(arm, C.ComputedTorque(ref, [100.0, 64.0], [20.0, 12.0]),
                             np.zeros(4))  # fmt: skip
        assert_same_rollouts(arm, C.JointPD(ref, 50.0, 5.0), np.zeros(4))

    fj_arm = _models()["flexible_joint"]
    fj = C.FlexibleJointBackstepping.from_model(fj_arm, gains=(2, 3, 4, 5), q1_ref=0.5)
    copy = roundtrip(fj)
    x = np.array([0.3, -0.2, 0.1, 0.4])
    assert copy.lyapunov(x) == fj.lyapunov(x)
    assert_same_rollouts(fj_arm, fj, x, dt=1e-4)


def test_shaper_and_reference_pickle_as_their_construction():
    zv = R.Shaper.zv(8.93, 0.05)
    custom = R.Shaper([0.25, 0.75], [0.0, 0.1])
    for shaper in (zv, C.ZVDShaper(5.0), custom):
        copy = roundtrip(shaper)
        assert copy.amplitudes.tobytes() == shaper.amplitudes.tobytes()
        assert copy.times.tobytes() == shaper.times.tobytes()
    ref = R.sinusoid([0.5, 0.1], 3.0, phase=0.2).shaped(zv)
    t = np.linspace(0.0, 2.0, 101)
    for a, b in zip(ref.eval(t), roundtrip(ref).eval(t), strict=True):
        assert a.tobytes() == b.tobytes()
    with pytest.raises(TypeError, match="only references made by the flexarm.references"):
        pickle.dumps(R.Reference(ref.native, "custom"))


@pytest.mark.parametrize("spec", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_every_example_specs_objects_pickle(spec):
    """The objects a spec resolves to (what the command line's Dask tasks carry), with the
    per-rollout models of a sweep: identical rollouts after pickling (a short run)."""
    r = load(EXAMPLES / spec)
    models = r.model if r.models is None else r.models[:3]
    kw = {**r.rollout_kwargs, "steps": 50, "record_every": 5}
    assert_same_rollouts(models, r.controller, r.x0[:3], **kw)
