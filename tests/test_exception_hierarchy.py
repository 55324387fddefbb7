"""One exception hierarchy: every error flexarm raises on purpose is a `fa.FlexarmError`, and
also the built-in exception it means (so `except ValueError` keeps working). The native
module raises the very same classes."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import _flexpy
from flexarm.cli.errors import UsageError
from flexarm.cli.spec import SpecError, validate

HIERARCHY = {
    fa.ParameterError: ValueError,
    fa.ParameterTypeError: TypeError,
    fa.SpecError: ValueError,
    fa.DegenerateSystemError: ValueError,
    fa.NumericalError: RuntimeError,
    fa.InternalError: RuntimeError,
}


@pytest.mark.parametrize("cls", list(HIERARCHY), ids=lambda c: c.__name__)
def test_every_error_is_a_flexarm_error_and_its_builtin(cls: type) -> None:
    assert issubclass(cls, fa.FlexarmError)
    assert issubclass(cls, HIERARCHY[cls])


def test_the_native_module_exports_the_same_classes() -> None:
    for name in ("FlexarmError", "ParameterError", "ParameterTypeError", "NumericalError",
                 "InternalError"):  # fmt: skip
        assert getattr(_flexpy, name) is getattr(fa, name)


def test_a_rust_parameter_error_is_a_parameter_error_naming_field_and_value() -> None:
    with pytest.raises(
        fa.ParameterError, match=r"m1 = -1 is invalid: expected a finite number > 0"
    ):
        fa.Acrobot(m1=-1.0)


def test_a_rust_model_error_is_a_numerical_error() -> None:
    # A second-order (centrifugally stiffened) link loses definiteness at a huge deflection.
    link = fa.FlexibleLink(1.0, 1.0, 10.0, 0.1, 0.1, modes=3, centrifugal_stiffening=True)
    with pytest.raises(fa.NumericalError) as info:
        link.forward_dynamics(np.array([0.0, 1.0, 0, 0, 0, 0, 0, 0]))
    assert isinstance(info.value, fa.FlexarmError)


def test_spec_and_usage_errors_are_flexarm_errors() -> None:
    with pytest.raises(SpecError) as info:
        validate({"model": {"kind": "acrobot", "m1": -1}})
    assert isinstance(info.value, fa.FlexarmError)
    assert isinstance(info.value, ValueError)
    assert info.value.key == "model.m1"
    assert issubclass(UsageError, fa.FlexarmError)
