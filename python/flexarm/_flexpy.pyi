"""Type stubs of the native module `flexarm._flexpy` (Rust, PyO3). Shapes in docstrings."""

from collections.abc import Callable, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "NumericalError",
    "InternalError",
    "Model",
    "Controller",
    "Reference",
    "Shaper",
    "SwitchCondition",
    "two_link_arm",
    "flexible_link",
    "planar_chain",
    "flexible_joint_arm",
    "modal_parts",
    "zero_input",
    "open_loop",
    "state_feedback",
    "joint_pd",
    "computed_torque",
    "collocated_pfl",
    "non_collocated_pfl",
    "energy_swing_up",
    "swing_up_target_energy",
    "saturated",
    "switching",
    "seed_backstepping",
    "flexible_joint_backstepping",
    "luenberger_observer",
    "rollout",
    "recorded_bytes",
    "split_output",
    "output_labels",
]

__version__: str

class NumericalError(RuntimeError): ...
class InternalError(RuntimeError): ...

_F64 = npt.NDArray[np.float64]

@final
class Model:
    """A native model (immutable, shareable across threads)."""

    @property
    def kind(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def nx(self) -> int: ...
    @property
    def n_joints(self) -> int: ...
    def mass_matrix(self, q: npt.ArrayLike) -> _F64:
        """`M(q)`, `(nq, nq)`."""
    def bias(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> _F64:
        """`h(q, qdot)`, `(nq,)`."""
    def input_matrix(self, q: npt.ArrayLike) -> _F64:
        """`B(q)`, `(nq, nu)`."""
    def forward_dynamics(self, x: npt.ArrayLike, u: npt.ArrayLike) -> _F64:
        """`xdot`, `(nx,)`."""
    def energy(self, x: npt.ArrayLike) -> tuple[float, float]:
        """`(kinetic, potential)` in J."""
    def dissipated_power(self, x: npt.ArrayLike) -> float: ...
    def output(self, x: npt.ArrayLike, name: str) -> _F64: ...
    def linearization(self, x: npt.ArrayLike, u: npt.ArrayLike) -> tuple[_F64, _F64]:
        """Exact `(A (nx, nx), B (nx, nu))`."""
    def output_jacobian(self, x: npt.ArrayLike, name: str) -> _F64:
        """Exact `C (ny, nx)`."""
    def deformed_shape(self, q: npt.ArrayLike, k: int) -> _F64:
        """`(n_links, k, 2)` points of the deformed links (m)."""
    def modal_info(self) -> list[dict[str, Any]]:
        """Per link: `n_modes`, `length`, `frequencies`, `tip_deflection`, `tip_slope`,
        `damping_ratio`."""
    def modal_parts(self, link: int) -> dict[str, Any]:
        """The `ModalParts` fields of one flexible link."""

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

def two_link_arm(
    m1: float,
    m2: float,
    l1: float,
    l2: float,
    lc1: float,
    lc2: float,
    i1: float,
    i2: float,
    b1: float,
    b2: float,
    gravity: Sequence[float],
    actuated: Sequence[bool],
) -> Model: ...
def flexible_link(
    modal: dict[str, Any],
    *,
    hub_inertia: float,
    tip_mass: float,
    tip_inertia: float = 0.0,
    gravity: float = 0.0,
    hub_friction: float = 0.0,
    centrifugal_stiffening: bool = False,
) -> Model: ...
def planar_chain(links: Sequence[dict[str, Any]], *, gravity: Sequence[float]) -> Model: ...
def flexible_joint_arm(
    links: Sequence[dict[str, Any]],
    joints: Sequence[dict[str, Any]],
    *,
    gravity: Sequence[float],
) -> Model: ...
def modal_parts(
    modal: dict[str, Any], *, tip_mass: float = 0.0, tip_inertia: float = 0.0
) -> dict[str, Any]: ...
def zero_input(nx: int, nu: int) -> Controller: ...
def open_loop(nx: int, u: npt.ArrayLike) -> Controller:
    """`u (N or 1, n_control_steps, nu)`."""

def state_feedback(
    gain: npt.ArrayLike,
    x_ref: Sequence[float],
    u_ff: Sequence[float],
    u_min: Sequence[float],
    u_max: Sequence[float],
    wrap: Sequence[bool],
) -> Controller: ...
def joint_pd(
    model: Model,
    reference: Reference,
    kp: npt.ArrayLike,
    kd: npt.ArrayLike,
    gravity_compensation: bool,
) -> Controller: ...
def computed_torque(
    model: Model, reference: Reference, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> Controller: ...
def collocated_pfl(
    model: Model, reference: Reference, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> Controller: ...
def non_collocated_pfl(
    model: Model,
    reference: Reference,
    kp: npt.ArrayLike,
    kd: npt.ArrayLike,
    det_min: float,
    policy: str,
) -> Controller: ...
def energy_swing_up(
    model: Model, q_top: Sequence[float], k1: float, k2: float, k3: float, u_max: float
) -> Controller: ...
def swing_up_target_energy(model: Model, q_top: Sequence[float]) -> float: ...
def saturated(inner: Controller, u_min: Sequence[float], u_max: Sequence[float]) -> Controller: ...
def switching(first: Controller, second: Controller, condition: SwitchCondition) -> Controller: ...
def seed_backstepping(model: Model, k1: float, k2: float, k3: float, k4: float) -> Controller: ...
def flexible_joint_backstepping(
    link_inertia: float,
    motor_inertia: float,
    stiffness: float,
    mgl: float,
    gains: Sequence[float],
    q1_ref: float,
) -> Controller: ...
def luenberger_observer(
    *,
    nx: int,
    nu: int,
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    c: npt.ArrayLike,
    l: npt.ArrayLike,
    c_meas: npt.ArrayLike,
    k: npt.ArrayLike,
    x_op: Sequence[float],
    u_op: Sequence[float],
    wrap: Sequence[bool],
    xhat0: Sequence[float],
    u_min: Sequence[float],
    u_max: Sequence[float],
    noise_std: Sequence[float],
    seed: int,
    period: float,
) -> Controller: ...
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
) -> dict[str, Any]:
    """Returns `x (N, T, nx)`, `u (N, T, nu)`, `x_final (N, nx)`, `status (N,) uint8`,
    `fail_step (N,) int64`, `y (N, T, ny)` (the recorded `outputs`) and `output_names`
    (`ny` labels)."""

def recorded_bytes(
    n: int, steps: int, record_every: int, nx: int, nu: int, ny: int = 0
) -> int | None: ...
def split_output(name: object) -> tuple[str, int | None]:
    """`'joint:0'` -> `('joint', 0)`; `'point:0.5'` -> `('point:0.5', None)`."""

def output_labels(model: Model, names: Sequence[str]) -> list[str]:
    """Labels of the `ny` columns `rollout(..., outputs=names)` records for `model`."""
