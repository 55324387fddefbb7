"""Joint references and input shapers.

A reference gives `(q_r, qd_r, qdd_r)(t)` for `n` joints (rad, rad/s, rad/s^2); controllers
that track (`JointPD`, `ComputedTorque`, `CollocatedPFL`, `NonCollocatedPFL`) take one.

```python
r = fa.references.quintic(q0=[0, 0], q1=[1, -0.5], duration=2.0)     # rest to rest
q, qd, qdd = r.eval(np.linspace(0, 3, 301))                          # (T, n) each
zv = fa.references.Shaper.zv(omega_n=2 * np.pi * 1.5, zeta=0.02)    # or fa.controllers.ZVShaper
r_s = r.shaped(zv)                                                   # sum_i A_i r(t - t_i)
```

Kinds: `setpoint(q)`, `step(before, after, t_step)`, `quintic(q0, q1, duration, t0=0)`
(`s = 10 tau^3 - 15 tau^4 + 6 tau^5`, held outside `[t0, t0 + duration]`),
`sinusoid(amplitude, omega, offset=0, phase=0)`, `piecewise_linear(times, values)` (linear
between knots, held outside, `qdd = 0`), `shaped(base, shaper)`. Scalars are a one-joint
reference. Evaluation happens in Rust (the same code the controllers run).

Shapers (Singer & Seering 1990): for a mode `(omega_n, zeta)`, `K = exp(-zeta pi /
sqrt(1 - zeta^2))`, half damped period `T/2 = pi / (omega_n sqrt(1 - zeta^2))`:
ZV `A = [1, K] / (1 + K)` at `[0, T/2]`; ZVD `A = [1, 2K, K^2] / (1 + K)^2` at `[0, T/2, T]`.
`residual_vibration(omega, zeta)` is Singer & Seering's percentage vibration `V` (1 for a
single impulse, 0 for none), `sensitivity(ratios)` the curve `V(ratio omega_n)`; undamped,
ZV's curve is `|cos(pi r / 2)|` and ZVD's `cos(pi r / 2)^2`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _flexpy
from ._validation import as_float_array, positive_float


def _vec(value: Any, name: str) -> np.ndarray:
    arr = as_float_array(value, name)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a number or a non-empty 1-D array, got shape {arr.shape}")
    return arr


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    return float(value)


def _like(value: Any, name: str, n: int, default: float) -> np.ndarray:
    if value is None:
        return np.full(n, default)
    arr = _vec(value, name)
    if arr.shape == (1,) and n > 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have shape ({n},), got {arr.shape}")
    return arr


# Pickling (e.g. to run on a Dask worker): a reference or shaper pickles as the call that made
# it, `(constructor name, arguments)`, and unpickling repeats the call, so the native object is
# rebuilt from the same numbers, bit for bit.
_Recipe = tuple[str, tuple[Any, ...], dict[str, Any]]


def _recorded(build: Callable[..., Reference]) -> Callable[..., Reference]:
    @functools.wraps(build)
    def constructor(*args: Any, **kwargs: Any) -> Reference:
        ref = build(*args, **kwargs)
        ref._recipe = (build.__name__, args, kwargs)
        return ref

    return constructor


def _rebuild_reference(name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Reference:
    return globals()[name](*args, **kwargs)


def _rebuild_shaper(name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Shaper:
    return Shaper(*args, **kwargs) if name == "__init__" else getattr(Shaper, name)(*args, **kwargs)


class Shaper:
    """An input shaper: impulses `amplitudes` (sum 1) at `times` (s, from 0)."""

    _recipe: _Recipe

    def __init__(self, amplitudes: Any, times: Any) -> None:
        self._native = _flexpy.Shaper(_vec(amplitudes, "amplitudes"), _vec(times, "times"))
        self._recipe = ("__init__", (amplitudes, times), {})

    @classmethod
    def _wrap(cls, native: _flexpy.Shaper, recipe: _Recipe) -> Shaper:
        obj = cls.__new__(cls)
        obj._native = native
        obj._recipe = recipe
        return obj

    @classmethod
    def zv(cls, omega_n: float, zeta: float = 0.0) -> Shaper:
        """Zero-vibration shaper for a mode `omega_n` (rad/s), damping ratio `zeta` in [0, 1)."""
        native = _flexpy.Shaper.zv(_number(omega_n, "omega_n"), _number(zeta, "zeta"))
        return cls._wrap(native, ("zv", (omega_n, zeta), {}))

    @classmethod
    def zvd(cls, omega_n: float, zeta: float = 0.0) -> Shaper:
        """Zero-vibration-derivative shaper (flat sensitivity at the design frequency)."""
        native = _flexpy.Shaper.zvd(_number(omega_n, "omega_n"), _number(zeta, "zeta"))
        return cls._wrap(native, ("zvd", (omega_n, zeta), {}))

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild_shaper, self._recipe)

    @property
    def native(self) -> _flexpy.Shaper:
        return self._native

    @property
    def amplitudes(self) -> np.ndarray:
        """Impulse amplitudes `(N,)` (dimensionless, sum 1)."""
        return self._native.amplitudes

    @property
    def times(self) -> np.ndarray:
        """Impulse times `(N,)` (s)."""
        return self._native.times

    @property
    def duration(self) -> float:
        """The delay the shaper adds (time of its last impulse, s)."""
        return self._native.duration

    def residual_vibration(self, omega: float, zeta: float = 0.0) -> float:
        """Singer & Seering's residual vibration `V` of a mode `(omega rad/s, zeta)`."""
        return self._native.residual_vibration(float(omega), float(zeta))

    def sensitivity(self, ratios: Any, omega_n: float, zeta: float = 0.0) -> np.ndarray:
        """`V(ratio * omega_n)` for each frequency ratio `(K,)` (the sensitivity curve)."""
        return self._native.sensitivity(
            positive_float(omega_n, "omega_n"), float(zeta), _vec(ratios, "ratios")
        )

    def shape(self, reference: Reference) -> Reference:
        """The shaped reference `sum_i A_i r(t - t_i)`."""
        return shaped(reference, self)

    def __repr__(self) -> str:
        return f"Shaper(amplitudes={self.amplitudes.tolist()}, times={self.times.tolist()})"


class Reference:
    """A joint reference for `n` joints (build with the functions of this module)."""

    _recipe: _Recipe | None = None  # set by the constructor functions below

    def __init__(self, native: _flexpy.Reference, description: str) -> None:
        self._native = native
        self._description = description

    def __reduce__(self) -> tuple[Any, ...]:
        if self._recipe is None:
            raise TypeError(
                f"cannot pickle {self!r}: only references made by the flexarm.references "
                "functions (setpoint, step, quintic, ...) can be pickled"
            )
        return (_rebuild_reference, self._recipe)

    @property
    def native(self) -> _flexpy.Reference:
        return self._native

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._native.n

    def eval(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`(q_r, qd_r, qdd_r)` at `t`: `(n,)` each for a scalar `t`, `(T, n)` for `t (T,)`."""
        arr = as_float_array(t, "t")
        q, qd, qdd = self._native.eval(arr.reshape(-1))
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def shaped(self, shaper: Shaper) -> Reference:
        """This reference convolved with `shaper`."""
        return shaped(self, shaper)

    # Constructors as class methods too.
    @staticmethod
    def setpoint(q: Any) -> Reference:
        return setpoint(q)

    @staticmethod
    def quintic(q0: Any, q1: Any, duration: float, t0: float = 0.0) -> Reference:
        return quintic(q0, q1, duration, t0)

    @staticmethod
    def sinusoid(amplitude: Any, omega: Any, offset: Any = None, phase: Any = None) -> Reference:
        return sinusoid(amplitude, omega, offset, phase)

    @staticmethod
    def piecewise_linear(times: Any, values: Any) -> Reference:
        return piecewise_linear(times, values)

    def __repr__(self) -> str:
        return f"Reference.{self._description} (n={self.n})"


def as_reference(value: Any, name: str = "reference") -> Reference:
    """A `Reference`, or a constant set point from a number / array."""
    if isinstance(value, Reference):
        return value
    if value is None:
        raise TypeError(f"{name} must be a Reference or a set point (number or array), got None")
    q = _vec(value, name)
    bad = ~np.isfinite(q)
    if bad.any():  # named here: setpoint() would call it `q`
        i = int(np.argmax(bad))
        raise ValueError(f"{name}[{i}] = {q[i]} is not finite")
    return setpoint(q)


@_recorded
def setpoint(q: Any) -> Reference:
    """Constant `q (n,)` (rad)."""
    return Reference(_flexpy.Reference.setpoint(_vec(q, "q")), "setpoint")


@_recorded
def step(before: Any, after: Any, t_step: float = 0.0) -> Reference:
    """`before` for `t < t_step`, `after` from `t_step` on (rad, s)."""
    b = _vec(before, "before")
    return Reference(
        _flexpy.Reference.step(b, _like(after, "after", b.size, 0.0), float(t_step)), "step"
    )


@_recorded
def quintic(q0: Any, q1: Any, duration: float, t0: float = 0.0) -> Reference:
    """Rest-to-rest quintic from `q0` to `q1` (rad) over `[t0, t0 + duration]` (s)."""
    a = _vec(q0, "q0")
    return Reference(
        _flexpy.Reference.quintic(a, _like(q1, "q1", a.size, 0.0), float(t0), float(duration)),
        "quintic",
    )


@_recorded
def sinusoid(amplitude: Any, omega: Any, offset: Any = None, phase: Any = None) -> Reference:
    """`offset + amplitude sin(omega t + phase)` (rad, rad/s, rad, rad); scalars broadcast."""
    a = _vec(amplitude, "amplitude")
    n = a.size
    return Reference(
        _flexpy.Reference.sinusoid(
            _like(offset, "offset", n, 0.0),
            a,
            _like(omega, "omega", n, 0.0),
            _like(phase, "phase", n, 0.0),
        ),
        "sinusoid",
    )


@_recorded
def piecewise_linear(times: Any, values: Any) -> Reference:
    """Knots `times (m,)` (s, strictly increasing) and `values (m,)` or `(m, n)` (rad)."""
    t = _vec(times, "times")
    v = as_float_array(values, "values")
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != t.size:
        raise ValueError(f"values must have shape ({t.size},) or ({t.size}, n), got {v.shape}")
    return Reference(_flexpy.Reference.piecewise_linear(t, v), "piecewise_linear")


@_recorded
def shaped(base: Reference, shaper: Shaper) -> Reference:
    """`base` convolved with `shaper`: `sum_i A_i base(t - t_i)`."""
    if not isinstance(base, Reference):
        raise TypeError(f"base must be a Reference, got {type(base).__name__}")
    if not isinstance(shaper, Shaper):
        raise TypeError(f"shaper must be a Shaper, got {type(shaper).__name__}")
    return Reference(_flexpy.Reference.shaped(base.native, shaper.native), "shaped")


__all__ = [
    "Reference",
    "Shaper",
    "as_reference",
    "piecewise_linear",
    "quintic",
    "setpoint",
    "shaped",
    "sinusoid",
    "step",
]
