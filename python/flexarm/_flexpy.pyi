"""Type stubs of the native module `flexarm._flexpy` (Rust, PyO3). Shapes in docstrings."""

from collections.abc import Callable, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

from flexarm.errors import FlexarmError as FlexarmError
from flexarm.errors import InternalError as InternalError
from flexarm.errors import NumericalError as NumericalError
from flexarm.errors import ParameterError as ParameterError
from flexarm.errors import ParameterTypeError as ParameterTypeError

__all__ = [
    "__version__",
    "FlexarmError",
    "NumericalError",
    "InternalError",
    "ParameterError",
    "ParameterTypeError",
    "Model",
    "Controller",
    "Reference",
    "Shaper",
    "Simulator",
    "SwitchCondition",
    "model_kinds",
    "schema",
    "preset",
    "build_model",
    "modal_parts",
    "build_controller",
    "controller_kinds",
    "check_controller_params",
    "controller_schema",
    "swing_up_target_energy",
    "rollout",
    "recorded_bytes",
    "release_record_memory",
    "record_cache_bytes",
    "RecordMemory",
    "rollout_settings",
    "split_output",
    "output_labels",
    "deformed_shapes",
    "build_info",
]

__version__: str

_F64 = npt.NDArray[np.float64]

@final
class Model:
    """A native model (immutable, shareable across threads)."""

    @property
    def kind(self) -> str:
        """The kind it was built as (`"acrobot"`, `"two_link"`, `"flexible_link"`, ...)."""
    @property
    def family(self) -> str:
        """The engine's model type (`"two_link"` for acrobots and pendubots too)."""
    def parameters(self) -> dict[str, Any]:
        """Every parameter, resolved (defaults and derived values filled in)."""
    @property
    def nq(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def nx(self) -> int: ...
    @property
    def n_joints(self) -> int: ...
    def extra_state_names(self) -> list[str]:
        """Labels of the states after `[q, qdot]` (`["i2"]` with motor inductance)."""
    def mass_matrix(self, q: npt.ArrayLike) -> _F64:
        """`M(q)`, `(nq, nq)`."""
    def bias(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> _F64:
        """`h(q, qdot)`, `(nq,)`."""
    def input_matrix(self, q: npt.ArrayLike) -> _F64:
        """`B(q)`, `(nq, nu)`."""
    def forward_dynamics(self, x: npt.ArrayLike, u: npt.ArrayLike) -> _F64:
        """`xdot`, `(nx,)`."""
    def energy(self, x: npt.ArrayLike) -> tuple[float, float]:
        """`(kinetic, potential)` in J (an inductor's `1/2 L i^2` counts as kinetic)."""
    def dissipated_power(self, x: npt.ArrayLike) -> float: ...
    def output(self, x: npt.ArrayLike, name: str) -> _F64: ...
    def linearization(self, x: npt.ArrayLike, u: npt.ArrayLike) -> tuple[_F64, _F64]:
        """Exact `(A (nx, nx), B (nx, nu))`."""
    def output_jacobian(self, x: npt.ArrayLike, name: str) -> _F64:
        """Exact `C (ny, nx)`."""
    def forward_dynamics_batch(self, x: npt.ArrayLike, u: npt.ArrayLike) -> _F64:
        """`xdot` of every row: `x (N, nx)`, `u (N, nu)` -> `(N, nx)`."""
    def mass_matrix_batch(self, q: npt.ArrayLike) -> _F64:
        """`M(q_i)` of every row of `q (N, nq)` -> `(N, nq, nq)`."""
    def input_matrix_batch(self, q: npt.ArrayLike) -> _F64:
        """`B(q_i)` of every row of `q (N, nq)` -> `(N, nq, nu)`."""
    def bias_batch(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> _F64:
        """`h(q_i, qdot_i)` of every row -> `(N, nq)`."""
    def energy_batch(self, x: npt.ArrayLike) -> _F64:
        """`(kinetic, potential)` of every row of `x (N, nx)` -> `(N, 2)` (J)."""
    def output_batch(self, x: npt.ArrayLike, name: str) -> _F64:
        """Output `name` of every row of `x (N, nx)` -> `(N, ny)`."""
    def linearization_batch(self, x: npt.ArrayLike, u: npt.ArrayLike) -> tuple[_F64, _F64]:
        """Exact `(A (N, nx, nx), B (N, nx, nu))` of every row."""
    def deformed_shape(self, q: npt.ArrayLike, k: int) -> _F64:
        """`(n_links, k, 2)` points of the deformed links (m)."""
    def modal_info(self) -> list[dict[str, Any]]:
        """Per link: `n_modes`, `length`, `frequencies`, `tip_deflection`, `tip_slope`,
        `damping_ratio`."""
    def modal_parts(self, link: int) -> dict[str, Any]:
        """The `ModalParts` fields of one flexible link."""

@final
class Simulator:
    """`N` persistent rollouts stepped one control period per call (`flexarm.Simulator`)."""

    def __new__(
        cls,
        models: Sequence[Model],
        x0: npt.ArrayLike,
        *,
        dt: float,
        control_every: int = 1,
        integrator: str = "rk4",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        state_bound: float = 1e6,
        threads: int | None = None,
        outputs: Sequence[str] = ...,
        controller: Controller | None = None,
    ) -> Simulator: ...
    def step(self, u: npt.ArrayLike | None = None, out: _F64 | None = None) -> _F64:
        """Advances by one control period under `u (N, nu)` (or the built-in controller);
        the states `(N, nx)`."""
    def reset(self, x0: npt.ArrayLike, mask: Sequence[bool] | None = None) -> None:
        """Starts all rollouts (or the masked ones) afresh from `x0 (N, nx)`."""
    def copy_state_into(self, out: _F64) -> None:
        """Copies the states into `out (N, nx)`."""
    @property
    def state(self) -> _F64:
        """`(N, nx)` read-only live view."""
    @property
    def outputs(self) -> _F64:
        """`(N, ny)` read-only live view."""
    @property
    def output_names(self) -> list[str]: ...
    @property
    def status(self) -> npt.NDArray[np.uint8]: ...
    @property
    def fail_step(self) -> npt.NDArray[np.int64]: ...
    @property
    def steps_taken(self) -> npt.NDArray[np.int64]: ...
    @property
    def n(self) -> int: ...
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def ny(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def control_every(self) -> int: ...
    @property
    def has_controller(self) -> bool: ...

@final
class Controller:
    """A native controller (immutable; per-rollout state lives in the engine)."""

    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def has_lyapunov(self) -> bool: ...
    @property
    def gain(self) -> _F64 | None:
        """`K (nu, nx)` of a plain state feedback, else `None`."""
    def control(self, t: float, x: npt.ArrayLike) -> _F64:
        """`u (nu,)` or `(N, nu)` from a fresh instance at `x (nx,)` or `(N, nx)`."""
    def lyapunov(self, x: npt.ArrayLike) -> Any:
        """The design's Lyapunov function at `x (..., nx)` -> `(...)`."""
    def errors(self, x: npt.ArrayLike) -> _F64:
        """The design's error coordinates at `x (..., nx)` -> `(..., ne)`."""

@final
class Reference:
    """A joint reference `(q_r, qd_r, qdd_r)(t)` for `n` joints."""

    @staticmethod
    def setpoint(q: npt.ArrayLike) -> Reference: ...
    @staticmethod
    def step(before: npt.ArrayLike, after: npt.ArrayLike, t_step: float) -> Reference: ...
    @staticmethod
    def quintic(q0: npt.ArrayLike, q1: npt.ArrayLike, t0: float, duration: float) -> Reference: ...
    @staticmethod
    def sinusoid(
        offset: npt.ArrayLike, amplitude: npt.ArrayLike, omega: npt.ArrayLike, phase: npt.ArrayLike
    ) -> Reference: ...
    @staticmethod
    def piecewise_linear(times: npt.ArrayLike, values: npt.ArrayLike) -> Reference: ...
    @staticmethod
    def shaped(base: Reference, shaper: Shaper) -> Reference: ...
    @property
    def n(self) -> int: ...
    def eval(self, t: npt.ArrayLike) -> tuple[_F64, _F64, _F64]:
        """`(q, qd, qdd)`, each `(T, n)`."""

@final
class Shaper:
    """An input shaper (impulses `amplitudes` at `times`)."""

    def __new__(cls, amplitudes: npt.ArrayLike, times: npt.ArrayLike) -> Shaper: ...
    @staticmethod
    def zv(omega_n: float, zeta: float) -> Shaper: ...
    @staticmethod
    def zvd(omega_n: float, zeta: float) -> Shaper: ...
    @property
    def amplitudes(self) -> _F64: ...
    @property
    def times(self) -> _F64: ...
    @property
    def duration(self) -> float: ...
    def residual_vibration(self, omega: float, zeta: float) -> float: ...
    def sensitivity(self, omega_n: float, zeta: float, ratios: npt.ArrayLike) -> _F64: ...

@final
class SwitchCondition:
    """A region of the state space (ball or quadratic sublevel set)."""

    @staticmethod
    def ball(
        center: npt.ArrayLike, scale: npt.ArrayLike, wrap: Sequence[bool]
    ) -> SwitchCondition: ...
    @staticmethod
    def quadratic(
        center: npt.ArrayLike, p: npt.ArrayLike, wrap: Sequence[bool], level: float
    ) -> SwitchCondition: ...
    def holds(self, x: npt.ArrayLike) -> Any:
        """`bool` for `x (nx,)`, `(N,)` bools for `x (N, nx)`."""

def model_kinds() -> list[str]:
    """The model kinds `build_model` knows: `two_link`, `acrobot`, `pendubot`,
    `flexible_link`, `planar_chain`, `flexible_joint_arm`."""

def schema(kind: str) -> dict[str, Any]:
    """The parameter schema of a model kind, described once in Rust (`flexcore::schema`):
    `{"kind", "title" (the Python class), "doc", "presets": {name: doc}, "input_names"
    (what the input at each joint is; a last entry with `{joint}` names any further joint),
    "params": [...]}`,
    each parameter `{"name", "unit" (SI), "doc", "type", "bounds", "default", "default_doc",
    "required", "choices", "schema"}`. `type` is one of `real`, `integer`, `bool`, `choice`
    (`choices` lists the options), `vector2` (`[x, y]`), `bool_list`, `real_or_list` (one
    number or one per mode), `tables` (a list of dicts described by the nested `schema`:
    links, joints) or `modal` (explicit modal arrays, the `ModalParts` fields). `bounds` is
    `"> 0"`, `">= 0"`, `"finite"`, `"[lo, hi]"`, `"fixed"` (must equal the default) or `""`.
    `default` is the value taken when the parameter is missing, or `None` with `default_doc`
    saying how it is derived (`"l1 / 2 (mid-link)"`) or what absence means, or with
    `required = True`."""

def preset(kind: str, name: str) -> dict[str, Any]:
    """The complete parameter dict of a named preset (`schema(kind)["presets"]`)."""

def build_model(kind: str, params: dict[str, Any]) -> Model:
    """Builds a model from a parameter dict (`schema(kind)`): missing parameters take the Rust
    defaults, unknown names are errors with a did-you-mean, every value is checked (errors
    name the field with its path, `links[1].length = -1 is invalid: expected ...`). Floats are
    numbers (not bools), vectors lists, tables lists of dicts, modal arrays dicts of arrays;
    `None` counts as not given. `build_model(m.kind, m.parameters())` rebuilds `m` bit for
    bit."""

def modal_parts(
    modal: dict[str, Any], *, tip_mass: float = 0.0, tip_inertia: float = 0.0
) -> dict[str, Any]: ...
def build_controller(kind: str, params: dict[str, Any], model: Model | None = None) -> Controller:
    """Builds the registered controller `kind` from its parameters (`controller_schema(kind)`),
    for `model` if the kind is model-based."""

def controller_kinds() -> list[str]:
    """The names of the registered native controller kinds."""

def check_controller_params(kind: str, params: dict[str, Any]) -> None:
    """Checks the given parameters of `kind` (types, choices, bounds) without building."""

def controller_schema(kind: str) -> dict[str, Any]:
    """`{"name", "doc", "needs_model", "params": [{"name", "unit", "doc", "type", "required",
    "default", "choices", "bound"}]}`."""

def deformed_shapes(model: Model, q: npt.ArrayLike, points_per_link: int) -> _F64:
    """`(M, n_links, k, 2)` points (m) of every link for `q (M, nq)`, `k = points_per_link`
    per link from joint to tip (two-link arms: straight links)."""

def build_info() -> dict[str, Any]:
    """How the module was compiled and the SIMD levels in use. Fixed at compile time: `arch`,
    `cpu_features` (those of `sse4.2`, `avx`, `avx2`, `fma`, `avx512f`, `neon` the build's
    target enables, e.g. `["sse4.2", "avx", "avx2", "fma"]` for `-C target-cpu=native` on an
    AVX2 x86-64), `debug` (debug assertions on). Read at run time: `simd_level` (every lane
    kernel's level, `"baseline"`, `"avx2"` or `"avx512"`: the one `FLEXARM_SIMD` asks for, capped
    at `simd_detected`, else `simd_detected`), `simd_detected` (the best level of this CPU) and
    `simd_lanes` (rollouts advanced together at `simd_level`: 16 for `"avx512"`, in two
    512-bit registers, else 4)."""

def swing_up_target_energy(model: Model, q_top: Sequence[float]) -> float: ...
def rollout(
    models: Sequence[Model],
    controller: Controller | Callable[[float, _F64], Any],
    x0: npt.ArrayLike,
    *,
    dt: float,
    steps: int,
    control_every: int = 1,
    record_every: int = 1,
    integrator: str = "rk4",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    state_bound: float = 1e6,
    threads: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
    outputs: Sequence[str] = ...,
    memory_limit: int | None = None,
    first_rollout: int | None = None,
    study_rollouts: int | None = None,
) -> dict[str, Any]:
    """Returns `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`, `status (N,) uint8`,
    `fail_step (N,) int64`, `y (N, T, ny)` (the recorded `outputs`) and `output_names`
    (`ny` labels)."""

def rollout_settings(
    *,
    dt: object,
    steps: object,
    control_every: object,
    record_every: object,
    integrator: object,
    rtol: object,
    atol: object,
    state_bound: object,
    threads: object,
) -> tuple[float, int, int, int, str, float, float, float, int | None]:
    """Checks rollout settings (errors name the argument and value) and returns them
    normalised: `(dt, steps, control_every, record_every, integrator, rtol, atol, state_bound,
    threads)`."""

def recorded_bytes(
    n: int, steps: int, record_every: int, nx: int, nu: int, ny: int = 0
) -> int | None: ...
def release_record_memory() -> int:
    """Frees the record cache (the memory of freed record arrays kept for the next batch, up
    to `FLEXARM_RECORD_CACHE_MB`); returns the bytes given back to the system."""

def record_cache_bytes() -> int:
    """Bytes the record cache holds now."""

@final
class RecordMemory:
    """The owner (`ndarray.base`) of a large record array's memory: when numpy frees the
    last array viewing it, the memory goes to the record cache for the next batch."""

def split_output(name: object) -> tuple[str, int | None]:
    """`'joint:0'` -> `('joint', 0)`; `'point:0.5'` -> `('point:0.5', None)`."""

def output_labels(model: Model, names: Sequence[str]) -> list[str]:
    """Labels of the `ny` columns `rollout(..., outputs=names)` records for `model`."""
