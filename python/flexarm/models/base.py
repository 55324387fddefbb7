"""The model protocol shared by every flexarm model (mirrors `flexcore::model`): the base
class `Model` (sizes, dynamics, energies, outputs, exact Jacobians, names; the protocol and
the conventions are described in the `flexarm.models` package docstring), `split_output` and
`native_models`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _flexpy
from .._validation import as_float_array, require_finite


def split_output(name: str) -> tuple[str, int | None]:
    """`'joint:0'` -> `('joint', 0)`; `'point:0.5'` -> `('point:0.5', None)`; `'point:0.5:1'`
    -> `('point:0.5', 1)`. The engine's one parser of output names (Rust); `ParameterError`
    naming the name for an unknown one, `ParameterTypeError` for a non-string."""
    return _flexpy.split_output(name)


class Model:
    """Base class of flexarm models: the protocol, implemented by the native twin."""

    _native: _flexpy.Model

    # Sizes -------------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Number of generalized coordinates (joint angles, then modal coordinates)."""
        return self._native.nq

    @property
    def nu(self) -> int:
        """Number of inputs (actuated joints)."""
        return self._native.nu

    @property
    def nx(self) -> int:
        """State size, `2 nq` plus any states after the velocities (the motor currents of a
        two-link arm with winding inductance)."""
        return self._native.nx

    @property
    def n_joints(self) -> int:
        return self._native.n_joints

    @property
    def native(self) -> _flexpy.Model:
        """The Rust model (immutable, shared by rollouts)."""
        return self._native

    @property
    def kind(self) -> str:
        """The model kind it was built as (`"acrobot"`, `"flexible_link"`, ...)."""
        return self._native.kind

    def parameters(self) -> dict[str, Any]:
        """Every parameter, resolved by Rust (defaults and derived values filled in):
        `flexarm._flexpy.build_model(m.kind, m.parameters())` rebuilds the model bit for bit."""
        return self._native.parameters()

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickles as the kind and its resolved parameters (the schema's names) plus the
        Python description; unpickling (on a Dask worker, say) rebuilds the native model from
        them, bit for bit."""
        description = {k: v for k, v in self.__dict__.items() if k != "_native"}
        return (_rebuild_model, (type(self), self.kind, self.parameters(), description))

    def actuated_joints(self) -> list[int]:
        """Indices of the joints that have a motor, in input order (from `B` at rest: a joint
        is actuated when an input acts on its coordinate)."""
        b = self.input_matrix(np.zeros(self.nq))
        return [j for j in range(self.n_joints) if np.any(b[j] != 0.0)]

    # Dynamics ----------------------------------------------------------------------------
    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        if _is_f64_vector(q, self._native.nq):
            return q  # the engine reads it as it is (and checks it is finite)
        arr = as_float_array(q, name, ndim=1)
        if arr.shape != (self.nq,):
            raise ValueError(f"{name} must have shape ({self.nq},), got {arr.shape}")
        return arr

    def _x(self, x: Any) -> np.ndarray:
        if _is_f64_vector(x, self._native.nx):
            return x
        arr = as_float_array(x, "x", ndim=1)
        if arr.shape != (self.nx,):
            raise ValueError(f"x must have shape ({self.nx},), got {arr.shape}")
        return arr

    def _u(self, u: Any) -> np.ndarray:
        arr = as_float_array(u, "u")
        if arr.ndim == 0:
            arr = arr.reshape(1)
        if arr.shape != (self.nu,):
            raise ValueError(f"u must have shape ({self.nu},), got {arr.shape}")
        return arr

    # Every query takes one state or a batch of rows: `(N, nx)` (or `(N, nq)`) in, `(N, ...)`
    # out, each row the same bits as the single call (the `*_batch` methods).
    def mass_matrix(self, q: Any) -> np.ndarray:
        """`M(q)`, shape `(nq, nq)`, symmetric positive definite; `q (N, nq)` gives
        `(N, nq, nq)`."""
        if _is_rows(q):
            return self.mass_matrix_batch(q)
        return self._native.mass_matrix(self._q(q))

    def bias(self, q: Any, qd: Any) -> np.ndarray:
        """`h(q, qdot)`, shape `(nq,)`: Coriolis, centrifugal, gravity, stiffness, damping;
        `q, qd (N, nq)` give `(N, nq)`."""
        if _is_rows(q):
            return self.bias_batch(q, qd)
        return self._native.bias(self._q(q), self._q(qd, "qd"))

    def input_matrix(self, q: Any) -> np.ndarray:
        """`B(q)`, shape `(nq, nu)`; `q (N, nq)` gives `(N, nq, nu)`."""
        if _is_rows(q):
            return self.input_matrix_batch(q)
        return self._native.input_matrix(self._q(q))

    def forward_dynamics(self, x: Any, u: Any = None) -> np.ndarray:
        """`xdot = f(x, u)`, shape `(nx,)`; `u` defaults to zero. `x` and `u` must be finite
        (`ValueError` naming the entry; a NaN would otherwise surface as a failed Cholesky
        solve, i.e. as a misleading `NumericalError` about the mass matrix). `x (N, nx)` and
        `u (N, nu)` give `(N, nx)`."""
        native = self._native
        if _are_f64_vectors(x, native.nx, u, native.nu):
            # Already what the engine reads in place (it checks finiteness): no conversion.
            return native.forward_dynamics(x, u)
        if _is_rows(x):
            return self.forward_dynamics_batch(x, u)
        u = np.zeros(self.nu) if u is None else u
        return native.forward_dynamics(self._finite_x(x), self._finite_u(u))

    def _finite_x(self, x: Any) -> np.ndarray:
        arr = self._x(x)
        require_finite(arr, "x")
        return arr

    def _finite_u(self, u: Any) -> np.ndarray:
        arr = self._u(u)
        require_finite(arr, "u")
        return arr

    def energy(self, x: Any) -> Any:
        """`(kinetic, potential)` energy in J; potential includes gravity and elastic energy,
        kinetic a motor winding's magnetic `1/2 L i^2` (with inductance). `x (N, nx)` gives an
        array `(N, 2)`."""
        if _is_rows(x):
            return self.energy_batch(x)
        return self._native.energy(self._x(x))

    def dissipated_power(self, x: Any) -> float:
        """Power lost to friction, structural damping and winding resistance (`R i^2`, with
        motor inductance) at `x` (W)."""
        return self._native.dissipated_power(self._x(x))

    def output(self, x: Any, name: str) -> np.ndarray:
        """Output `name` at state `x` (see the module docstring for names); `x (N, nx)` gives
        `(N, ny)`."""
        if _is_rows(x):
            return self.output_batch(x, name)
        base, index = split_output(name)
        y = self._native.output(self._x(x), base)
        if index is None:
            return y
        if index >= y.shape[0]:
            raise ValueError(f"output {name!r}: index {index} out of range (size {y.shape[0]})")
        return y[index : index + 1]

    def output_jacobian(self, x: Any, name: str) -> np.ndarray:
        """Exact `dy/dx`, shape `(ny, nx)`."""
        base, index = split_output(name)
        c = self._native.output_jacobian(self._x(x), base)
        if index is None:
            return c
        if index >= c.shape[0]:
            raise ValueError(f"output {name!r}: index {index} out of range (size {c.shape[0]})")
        return c[index : index + 1]

    def linearization(self, x: Any, u: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Exact `(A (nx, nx), B (nx, nu))` of `xdot = f(x, u)` (forward-mode dual numbers);
        `x (N, nx)`, `u (N, nu)` give `(A (N, nx, nx), B (N, nx, nu))`."""
        native = self._native
        if _are_f64_vectors(x, native.nx, u, native.nu):
            return native.linearization(x, u)
        if _is_rows(x):
            return self.linearization_batch(x, u)
        u = np.zeros(self.nu) if u is None else u
        return self._native.linearization(self._finite_x(x), self._finite_u(u))

    # Batches: `(N, ...)` rows in, `(N, ...)` out; each row the same bits as the single call.
    def forward_dynamics_batch(self, x: Any, u: Any = None) -> np.ndarray:
        """`f(x_i, u_i)` of every row: `x (N, nx)`, `u (N, nu)` (default zero) -> `(N, nx)`."""
        x = as_float_array(x, "x")
        u = np.zeros((x.shape[0] if x.ndim == 2 else 1, self.nu)) if u is None else u
        return self._native.forward_dynamics_batch(x, self._u_rows(u))

    def mass_matrix_batch(self, q: Any) -> np.ndarray:
        """`M(q_i)` of every row of `q (N, nq)` -> `(N, nq, nq)`."""
        return self._native.mass_matrix_batch(q)

    def bias_batch(self, q: Any, qd: Any) -> np.ndarray:
        """`h(q_i, qdot_i)` of every row: `q (N, nq)`, `qd (N, nq)` -> `(N, nq)`."""
        return self._native.bias_batch(q, qd)

    def input_matrix_batch(self, q: Any) -> np.ndarray:
        """`B(q_i)` of every row of `q (N, nq)` -> `(N, nq, nu)`."""
        return self._native.input_matrix_batch(q)

    def energy_batch(self, x: Any) -> np.ndarray:
        """`(kinetic, potential)` (J) of every row of `x (N, nx)` -> `(N, 2)`."""
        return self._native.energy_batch(x)

    def output_batch(self, x: Any, name: str) -> np.ndarray:
        """Output `name` of every row of `x (N, nx)` -> `(N, ny)`."""
        base, index = split_output(name)
        y = self._native.output_batch(x, base)
        if index is None:
            return y
        if index >= y.shape[1]:
            raise ValueError(f"output {name!r}: index {index} out of range (size {y.shape[1]})")
        return y[:, index : index + 1]

    def linearization_batch(self, x: Any, u: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Exact `(A (N, nx, nx), B (N, nx, nu))` at every row of `x (N, nx)`, `u (N, nu)`."""
        x = as_float_array(x, "x")
        u = np.zeros((x.shape[0] if x.ndim == 2 else 1, self.nu)) if u is None else u
        return self._native.linearization_batch(x, self._u_rows(u))

    def _u_rows(self, u: Any) -> np.ndarray:
        arr = as_float_array(u, "u")
        return arr[:, None] if arr.ndim == 1 and self.nu == 1 else arr

    # Names -------------------------------------------------------------------------------
    def coordinate_names(self) -> list[str]:
        return [f"theta{i + 1}" for i in range(self.n_joints)] + [
            f"delta{i + 1}" for i in range(self.nq - self.n_joints)
        ]

    def state_names(self) -> list[str]:
        """`theta1, ..., dtheta1, ...`, then the states after the velocities (`i2`: the
        elbow motor's current, A)."""
        q = self.coordinate_names()
        return q + ["d" + name for name in q] + list(self._native.extra_state_names())

    def input_names(self) -> list[str]:
        """`tau<j>` after the joint `j` (from 1) each input acts on: `["tau2"]` for the
        Acrobot's elbow."""
        return [f"tau{j + 1}" for j in self.actuated_joints()]

    def output_names(self, name: str) -> list[str]:
        x0 = np.zeros(self.nx)
        base, index = split_output(name)
        n = self._native.output(x0, base).shape[0]
        if base == "tip_position":
            labels = ["tip_x", "tip_y"]
        else:
            labels = [f"{base}[{i}]" for i in range(n)]
        return labels if index is None else [labels[index]]

    def check_state(self, x: Any, name: str = "x") -> np.ndarray:
        """A finite state of shape `(nx,)`."""
        arr = self._x(x)
        require_finite(arr, name)
        return arr


_FLOAT64 = np.dtype(np.float64)


def _is_rows(v: Any) -> bool:
    """Whether a query's argument is a batch of rows (2-D). A ragged or non-numeric value is
    not: the single call's checks then name what is wrong with it."""
    ndim = getattr(v, "ndim", None)
    if ndim is None and isinstance(v, (list, tuple)):
        try:
            ndim = np.ndim(v)
        except ValueError:
            return False
    return ndim == 2


def _is_f64_vector(v: Any, n: int) -> bool:
    """`v` is already what the engine reads in place (a native float64 vector of length `n`;
    the builtin dtype is a singleton, so `is` is the cheap exact test)."""
    return type(v) is np.ndarray and v.dtype is _FLOAT64 and v.shape == (n,)


def _are_f64_vectors(x: Any, nx: int, u: Any, nu: int) -> bool:
    """`_is_f64_vector(x, nx) and _is_f64_vector(u, nu)` in one call: on the path of every
    single `forward_dynamics` from Python, where each Python call is a noticeable share."""
    return (
        type(x) is np.ndarray
        and type(u) is np.ndarray
        and x.dtype is _FLOAT64
        and u.dtype is _FLOAT64
        and x.shape == (nx,)
        and u.shape == (nu,)
    )


def _rebuild_model(
    cls: type[Model], kind: str, params: dict[str, Any], description: dict[str, Any]
) -> Model:
    model = cls.__new__(cls)
    model.__dict__.update(description)
    model._native = _flexpy.build_model(kind, params)
    return model


def schema_defaults(kind: str) -> dict[str, Any]:
    """`{name: default}` of a Rust model schema (`None` where the default is derived or the
    parameter is optional or required); lists become tuples (the dataclass convention)."""
    out: dict[str, Any] = {}
    for p in _flexpy.schema(kind)["params"]:
        d = p["default"]
        out[p["name"]] = tuple(d) if isinstance(d, list) else d
    return out


def _tuples(params: dict[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}


def _listed(value: Any) -> Any:
    """A tuple or array as a list of Python scalars, a numpy scalar as a Python one (what the
    native builder reads); anything else as it is, for Rust to refuse by name if it is of
    the wrong type."""
    if isinstance(value, tuple | list | np.ndarray):
        return [v.item() if isinstance(v, np.generic) else v for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


class LinkedModel(Model):
    """Shared methods of the models with links (deformed shapes, modal data, frequencies)."""

    def deformed_shape(self, x: Any, k: int = 50) -> np.ndarray:
        """Points of every deformed link in the base frame, `(n_links, k, 2)` (m), from joint
        to tip; `x` is a state `(nx,)` or coordinates `(nq,)`."""
        arr = np.ascontiguousarray(x, dtype=np.float64)
        if arr.shape == (self.nx,):
            arr = arr[: self.nq]
        return self._native.deformed_shape(self._q(arr, "x"), int(k))

    def modal_info(self) -> list[dict[str, Any]]:
        """Per link: `n_modes`, `length`, `frequencies` (rad/s, of the clamped eigenproblem the
        shapes come from), `tip_deflection`, `tip_slope` (1/m), `damping_ratio`."""
        return self._native.modal_info()

    def modal_frequencies(self) -> list[np.ndarray]:
        """Per link, the clamped (joint locked) natural frequencies of its assumed modes
        (rad/s); empty for rigid links."""
        return [d["frequencies"] for d in self.modal_info()]

    def modal_parts(self, link: int = 0) -> dict[str, Any]:
        """The explicit modal description of link `link` (`ModalParts` fields)."""
        return self._native.modal_parts(int(link))

    def natural_frequencies(self, x: Any = None, u: Any = None) -> np.ndarray:
        """Frequencies (rad/s, ascending) of the oscillatory eigenvalues of the linearization
        at `x` (default: rest at zero), `|Im lambda|` of each complex pair; with damping these
        are damped frequencies. At rest without gravity these are the assumed-modes
        approximations of the hub-pinned frequencies (converging from above)."""
        x = np.zeros(self.nx) if x is None else x
        a, _ = self.linearization(x, u)
        ev = np.linalg.eigvals(a)
        im = np.sort(ev.imag[ev.imag > 1e-9 * max(1.0, float(np.abs(ev).max()))])
        return im


def native_models(model: Model | Sequence[Model]) -> list[_flexpy.Model]:
    """One model (shared) or one per rollout, as native objects."""
    if isinstance(model, Model):
        return [model.native]
    if isinstance(model, Sequence) and model and all(isinstance(m, Model) for m in model):
        first = model[0]
        checked: set[int] = set()  # a batch often repeats a few plants: check each once
        for i, m in enumerate(model):
            if id(m) in checked:
                continue
            checked.add(id(m))
            if m.nx != first.nx or m.nu != first.nu or m.native.family != first.native.family:
                raise ValueError(
                    f"model[{i}] ({m.native.kind}, nx={m.nx}, nu={m.nu}) does not match model[0] "
                    f"({first.native.kind}, nx={first.nx}, nu={first.nu})"
                )
        return [m.native for m in model]
    raise TypeError(
        f"model must be a flexarm model or a non-empty list of them, got {type(model).__name__}"
    )


__all__ = ["Model", "native_models", "schema_defaults", "split_output"]
