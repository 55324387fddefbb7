"""The binding validates once (issue 11): a value of the wrong Python type is a
`ParameterTypeError` (a `TypeError`) naming the field, the type expected and the type given; a
value of the right type but out of range or of the wrong size is a `ParameterError` (a
`ValueError`) naming the field and the value. The Python classes only pass values on, so
their errors are these. Numpy arrays that are strided, unaligned or of the other byte order are
read as copies, to the same bits as the plain array."""

from __future__ import annotations

import re

import numpy as np
import pytest

import flexarm as fa
from flexarm import _flexpy
from flexarm import controllers as C

BEAM = {"length": 1.0, "linear_density": 1.0, "flexural_rigidity": 10.0}
RIGID = {"body": "rigid", "mass": 1.0, "length": 1.0}

WRONG_TYPES = [
    # kind, params, field, expected, given type
    ("two_link", {"m1": "heavy"}, "m1", "a number", "str"),
    ("two_link", {"m1": True}, "m1", "a number", "bool"),
    ("two_link", {"b1": None}, "b1", "a number", "NoneType"),
    ("two_link", {"gravity": 9.81}, "gravity", "a 2-vector of numbers", "float"),
    ("two_link", {"gravity": "down"}, "gravity", "a 2-vector of numbers", "str"),
    ("two_link", {"gravity": [0.0, None]}, "gravity[1]", "a number", "NoneType"),
    ("two_link", {"actuated": [True, 1]}, "actuated[1]", "a bool", "int"),
    ("two_link", {"input_type": 3}, "input_type", "a string", "int"),
    ("flexible_link", {**BEAM, "modes": 2.0}, "modes", "an integer >= 0", "float"),
    ("flexible_link", {**BEAM, "boundary": None}, "boundary", "a string", "NoneType"),
    ("flexible_link", {**BEAM, "damping_ratio": "low"}, "damping_ratio", "a number", "str"),
    ("flexible_link", {**BEAM, "damping_ratio": [0.1, "a"]}, "damping_ratio[1]", "a number",
     "str"),
    ("flexible_link", {**BEAM, "centrifugal_stiffening": "yes"}, "centrifugal_stiffening",
     "True or False", "str"),
    ("flexible_link", {"modal": "abc"}, "modal", "a mapping of ModalParts fields", "str"),
    ("planar_chain", {"links": "rigid"}, "links", "a list of", "str"),
    ("planar_chain", {"links": [3]}, "links[0]", "a dict of parameters", "int"),
    ("planar_chain", {"links": [{**RIGID, "mass": "1"}]}, "links[0].mass", "a number", "str"),
    ("flexible_joint_arm", {"links": [RIGID], "joints": [{"motor_inertia": 0.1,
     "stiffness": [50.0]}]}, "joints[0].stiffness", "a number", "list"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("kind", "params", "field", "expected", "given"),
    WRONG_TYPES,
    ids=[f"{c[0]}.{c[2]}" for c in WRONG_TYPES],
)
def test_a_wrong_type_is_a_type_error_naming_field_expected_and_given(
    kind, params, field, expected, given
) -> None:
    pattern = rf"^{re.escape(field)} must be {re.escape(expected)}.*, got {given}\b"
    with pytest.raises(fa.ParameterTypeError, match=pattern) as info:
        _flexpy.build_model(kind, params)
    assert isinstance(info.value, TypeError) and not isinstance(info.value, ValueError)


WRONG_VALUES = [
    ("two_link", {"m1": -1.0}, r"^m1 = -1 is invalid: expected"),
    ("two_link", {"m1": 10**400}, r"^m1 = 1000.* is invalid: expected a finite number"),
    ("two_link", {"gravity": [0.0, 1.0, 2.0]},
     r"^gravity = \[0\.0, 1\.0, 2\.0\] is invalid: expected a 2-vector of numbers"),
    ("two_link", {"input_type": "current"}, r"^input_type = .*current.* is invalid"),
    ("flexible_link", {**BEAM, "modes": 10**30}, r"^modes = 10{30} is invalid"),
    ("flexible_link", {**BEAM, "damping_ratio": [[0.1]]}, r"^damping_ratio = .* is invalid"),
    ("planar_chain", {"links": [{**RIGID, "mass": 0.0}]}, r"^links\[0\]\.mass = 0 is invalid"),
]  # fmt: skip


@pytest.mark.parametrize(("kind", "params", "pattern"), WRONG_VALUES)
def test_a_wrong_value_is_a_value_error_naming_field_and_value(kind, params, pattern) -> None:
    with pytest.raises(fa.ParameterError, match=pattern) as info:
        _flexpy.build_model(kind, params)
    assert not isinstance(info.value, TypeError)


def test_the_python_classes_pass_rusts_errors_through() -> None:
    # The classes only normalise (tuples to lists, a bare g to (0, -g)): the error is Rust's.
    with pytest.raises(fa.ParameterTypeError, match=r"^m1 must be a number, got str 'heavy'$"):
        fa.TwoLinkArm(m1="heavy")
    with pytest.raises(fa.ParameterTypeError, match=r"^gear\[0\] must be a number, got str"):
        fa.TwoLinkArm(gear=("2", 1.0))
    with pytest.raises(fa.ParameterError, match=r"^gear = \[1\.0\] is invalid: expected a 2-vec"):
        fa.TwoLinkArm(gear=(1.0,))
    with pytest.raises(fa.ParameterTypeError, match=r"^tip_mass must be a number, got NoneType"):
        fa.FlexibleLink(1.0, 1.0, 10.0, tip_mass=None)
    with pytest.raises(fa.ParameterTypeError, match=r"^links\[0\]\.length must be a number"):
        fa.PlanarChain([fa.Link.rigid(1.0, "long")])
    # A bare number is still shorthand for (0, -g), and the resolved vector is kept.
    assert fa.FlexibleLink(1.0, 1.0, 10.0, gravity=9.81).parameters()["gravity"] == [0.0, -9.81]
    assert fa.PlanarChain([fa.Link.rigid(1, 1)], gravity=(0, -10)).gravity == (0.0, -10.0)


def unaligned(a: np.ndarray) -> np.ndarray:
    """A copy of `a` whose data starts one byte into its buffer (as Dask's zero-copy buffers
    may)."""
    out = np.ndarray(a.shape, dtype=np.float64, buffer=bytearray(a.nbytes + 1), offset=1)
    out[...] = a
    assert not out.flags.aligned
    return out


def variants(a: np.ndarray) -> list[np.ndarray]:
    strided = np.zeros((*a.shape[:-1], 2 * a.shape[-1]))
    strided[..., ::2] = a
    out = [unaligned(a), strided[..., ::2], a.astype(">f8"), a.tolist()]
    assert not out[1].flags.c_contiguous
    return out


def test_strided_unaligned_and_byteswapped_arrays_are_read_as_copies() -> None:
    native = fa.Acrobot.seed().native
    x = np.array([0.3, -0.2, 0.1, 0.5])
    u = np.array([0.7])
    rows = np.stack([x, 2 * x, -x])
    u_rows = np.array([[0.7], [0.1], [-0.3]])
    want = {
        "f": native.forward_dynamics(x, u).tobytes(),
        "M": native.mass_matrix(x[:2]).tobytes(),
        "f_batch": native.forward_dynamics_batch(rows, u_rows).tobytes(),
        "M_batch": native.mass_matrix_batch(rows[:, :2]).tobytes(),
    }
    for xv, rv, qv in zip(variants(x), variants(rows), variants(rows[:, :2]), strict=True):
        assert native.forward_dynamics(xv, u).tobytes() == want["f"]
        assert native.mass_matrix(np.asarray(xv)[:2]).tobytes() == want["M"]
        assert native.forward_dynamics_batch(rv, u_rows).tobytes() == want["f_batch"]
        assert native.mass_matrix_batch(qv).tobytes() == want["M_batch"]


def test_a_rollout_from_an_unaligned_state_equals_the_plain_one() -> None:
    arm = fa.Acrobot.seed()
    x0 = np.array([[0.3, -0.2, 0.1, 0.5], [0.1, 0.0, 0.0, -0.2]])
    ctrl = C.OpenLoop(np.full((10, 1), 0.5))
    plain = fa.rollout(arm, ctrl, x0, dt=1e-3, steps=10)
    for x0v in variants(x0):
        other = fa.rollout(arm, ctrl, x0v, dt=1e-3, steps=10)
        assert other.x.tobytes() == plain.x.tobytes()
