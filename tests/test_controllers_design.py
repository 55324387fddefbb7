"""Gain design in the controller library (what the CLI's spec builders call), and the native
registry's descriptions against the Python classes."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import flexarm as fa
from flexarm import _flexpy
from flexarm import controllers as C

ACRO = fa.Acrobot.spong1995()
LINK = fa.FlexibleLink(1.0, 1.0, 10.0, hub_inertia=0.1, tip_mass=0.1, modes=3)


@pytest.mark.parametrize("model", [ACRO, LINK, fa.Pendubot()], ids=["acrobot", "link", "pendubot"])
def test_actuated_joints_match_the_input_matrix(model) -> None:
    b = np.asarray(model.input_matrix(np.zeros(model.nq))).reshape(model.nq, model.nu)
    joints = C.actuated_joints(model)
    assert len(joints) == model.nu
    for k, j in enumerate(joints):
        assert b[j, k] != 0.0 and j < model.n_joints


def test_pd_gains_are_j_w2_and_2_z_w_j_exactly() -> None:
    kp, kd = C.pd_gains(4.0, 0.7, 2, inertia=[2.0, 3.0])
    assert kp == [2.0 * 16.0, 3.0 * 16.0] and kd == [2.0 * 0.7 * 4.0 * 2.0, 2.0 * 0.7 * 4.0 * 3.0]
    assert C.pd_gains([1.0, 2.0], 1.0, 2) == ([1.0, 4.0], [2.0, 4.0])


def test_joint_pd_from_natural_frequency_scales_by_the_joint_inertia() -> None:
    q = np.array([0.3, -0.2])
    ctrl = C.JointPD.from_natural_frequency(ACRO, [0.0], 5.0, 0.5, q=q)
    j = ACRO.mass_matrix(q)[1, 1]
    assert ctrl.kp == [j * 25.0] and ctrl.kd == [2.0 * 0.5 * 5.0 * j]
    assert C.ComputedTorque.from_natural_frequency(ACRO, [0.0, 0.0], 2.0).kp == [4.0, 4.0]
    assert C.CollocatedPFL.from_natural_frequency(ACRO, [0.0], 2.0, 0.5).kd == [2.0]


def test_state_feedback_lqr_refuses_a_point_that_is_not_an_equilibrium() -> None:
    top = np.array([np.pi, 0.0, 0.0, 0.0])
    ctrl = C.StateFeedback.lqr(ACRO, top, np.eye(4), np.eye(1), wrap_angles=True)
    np.testing.assert_array_equal(ctrl.K, fa.lqr(ACRO, top, np.eye(4), np.eye(1)))
    with pytest.raises(ValueError, match=r"not an equilibrium of the model \(\|xdot\| = "):
        C.StateFeedback.lqr(ACRO, [1.0, 0.0, 0.0, 0.0], np.eye(4), np.eye(1))


def test_saturated_limit_broadcasts_a_number_and_passes_none() -> None:
    inner = C.ZeroInput()
    assert C.Saturated.limit(inner, None, 2) is inner
    assert C.Saturated.limit(inner, 3, 2).u_max == [3.0, 3.0]
    assert C.select_joints([1.0, 2.0, 3.0], [2, 0]) == [3.0, 1.0]
    assert C.select_joints(4.0, [2, 0]) == 4.0


NATIVE = [
    C.ZeroInput, C.OpenLoop, C.StateFeedback, C.JointPD, C.ComputedTorque, C.CollocatedPFL,
    C.NonCollocatedPFL, C.EnergySwingUp, C.Saturated, C.Switching, C.SeedBackstepping,
    C.FlexibleJointBackstepping, C.LuenbergerObserver, C.MLP, C.Fuzzy, C.Population,
    C.TrajectoryTracking, C.LQI, C.Disturbed, C.OutputLinearization, C.PID, C.SensorActuator,
    C.JointPDStrainFeedback,
]  # fmt: skip


def test_every_registered_kind_has_a_python_class_and_a_schema() -> None:
    assert sorted(c.kind for c in NATIVE) == sorted(_flexpy.controller_kinds())
    for cls in NATIVE:
        schema = cls.schema()
        assert schema["name"] == cls.kind and schema["doc"]
        for p in schema["params"]:
            assert p["doc"] and p["type"]


@pytest.mark.parametrize("cls", NATIVE, ids=[c.kind for c in NATIVE])
def test_python_defaults_equal_the_rust_schema(cls) -> None:
    # A parameter the class and the native kind share by name has the same default.
    rust = {p["name"]: p for p in cls.schema()["params"]}
    for name, par in inspect.signature(cls.__init__).parameters.items():
        if name in rust and par.default is not inspect.Parameter.empty:
            if rust[name]["required"] or rust[name]["default"] is None:
                continue
            default = par.default
            if isinstance(default, tuple):
                continue
            assert default == rust[name]["default"], (cls.kind, name)


def test_the_registry_validates_names_types_and_bounds() -> None:
    unknown = r"kind = \"no_pid\" is invalid: expected one of zero_input"
    with pytest.raises(ValueError, match=unknown):
        _flexpy.controller_schema("no_pid")
    with pytest.raises(ValueError, match=r"kd = missing is invalid"):
        _flexpy.build_controller("joint_pd", {"reference": fa.references.setpoint([0.0]).native,
                                              "kp": 1.0}, ACRO.native)  # fmt: skip
    with pytest.raises(ValueError, match=r"gain = given is invalid: expected one of the param"):
        _flexpy.check_controller_params("seed_backstepping", {"gain": 1.0})
    with pytest.raises(ValueError, match=r"k4 = -1 is invalid: expected a finite number > 0"):
        _flexpy.check_controller_params("seed_backstepping", {"k4": -1.0})
    with pytest.raises(TypeError, match=r"k1 must be a number, got str"):
        _flexpy.check_controller_params("seed_backstepping", {"k1": "1"})
