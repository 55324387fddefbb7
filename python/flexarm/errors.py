"""The exceptions flexarm raises on purpose: one hierarchy under `FlexarmError`.

Each subclass is also the built-in exception it means, so `except ValueError` keeps working:

- `ParameterError` (also a `ValueError`): a parameter or argument is out of its valid range;
  the message names the field and the value (`links[1].length = -1 is invalid: expected a
  finite number > 0`).
- `ParameterTypeError` (a `TypeError`): an argument has the wrong type.
- `SpecError` (a `ValueError`): a run specification (TOML) is invalid, at a dotted `key`.
- `DegenerateSystemError` (a `ValueError`): a linear system has no finite set of zeros
  (`C = 0`, a pencil of deficient normal rank).
- `NumericalError` (a `RuntimeError`): a model cannot be evaluated at a state (a mass matrix
  that is not positive definite).
- `InternalError` (a `RuntimeError`): a bug in flexarm (a Rust panic was caught).

The native module raises `ParameterError`, `ParameterTypeError`, `NumericalError` and
`InternalError` itself (Rust validates every parameter once; Python lets its errors through).
This module imports nothing from flexarm, so the native module can import it while
`flexarm/__init__.py` is still running.
"""

from __future__ import annotations


class FlexarmError(Exception):
    """Base class of every exception flexarm raises on purpose."""


class ParameterError(FlexarmError, ValueError):
    """A parameter or argument out of its valid range; the message names field and value."""


class ParameterTypeError(FlexarmError, TypeError):
    """An argument of the wrong type; the message names the argument and the type given."""


class NumericalError(FlexarmError, RuntimeError):
    """A numerical failure evaluating a model (e.g. a mass matrix that is not positive
    definite at the state given)."""


class InternalError(FlexarmError, RuntimeError):
    """A bug in flexarm (a Rust panic was caught); please report it."""


class SpecError(FlexarmError, ValueError):
    """A problem in a run specification, at a dotted `key` (empty for the whole file)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"key '{key}': {message}" if key else message)
        self.key = key
        self.message = message


class DegenerateSystemError(FlexarmError, ValueError):
    """The output's linearization is degenerate: `C` (and `D`) identically zero, or the
    Rosenbrock matrix is rank deficient for every `s` (normal rank deficient), so the zeros
    are not a finite set."""


__all__ = [
    "DegenerateSystemError",
    "FlexarmError",
    "InternalError",
    "NumericalError",
    "ParameterError",
    "ParameterTypeError",
    "SpecError",
]
