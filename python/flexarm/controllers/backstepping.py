"""Backstepping (`flexcore::control::backstepping`): the seed's Acrobot sketch
(`SeedBackstepping`, implemented as written) and full backstepping for the flexible-joint arm
(`FlexibleJointBackstepping`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _flexpy
from .._validation import as_float_array
from ..angles import wrap_angle
from ..models import Model
from ._base import NativeController


class SeedBackstepping(NativeController):
    """The seed text's backstepping sketch for the Acrobot, implemented as it is written.

    In flexarm's angles the seed's equilibrium `theta = 0` is the upright `(pi, 0)`
    (docs/design.md slip 1). Errors (angle errors wrapped): `e1 = theta1 - pi`, `e2 = theta1' + k1
    e1`, `e3 = theta2`, `e4 = theta2' + k3 e3`; `tau = k4 e4 + dynamic compensation`, where the
    compensation is the collocated PFL torque that imposes a commanded elbow acceleration
    (slip 4), `v = -k3 theta2' - e3 - k4 e4`, so `(e3, e4)` obeys `e3' = e4 - k3 e3`, `e4' = -e3
    - k4 e4` and link 2 converges. `alpha1, alpha2` of the seed's link-1 steps are never used:
    link 1 has no actuator.

    What it does (slip 5): the design regulates the output `theta2` only, so link 1 is left
    to the **zero dynamics of the output theta2**: with `theta2 = 0` frozen the unactuated first
    row reads `M11(0) phi1'' + G1(phi1, 0) = 0`; for the seed's arm (8 kg point masses, 1 m
    links) `M11 = 20`, `G1 = -160 sin phi1` about the upright, so `20 phi1'' = 160 phi1`:
    theta1 departs at `sqrt(8) = 2.83 /s` (measured in `tests/test_controllers_underactuated.py`).
    Contrast the seed's `12 th2'' - 80 th2 = 0`, rate `sqrt(80/12) = 2.582 /s`: the zero
    dynamics of the *other* output, `theta1` (what `NonCollocatedPFL` holding `theta1 = pi`
    leaves to link 2). Both are unstable: no output feedback of this kind balances the
    Acrobot; use LQR, or `swing_up_and_balance`. `lyapunov(x) = (e1^2 + ... + e4^2)/2` grows
    along the closed loop: it is not a Lyapunov function of it.

    Gains `k1..k4 > 0` (1/s). The model must be an Acrobot (two coordinates, elbow actuated).
    """

    kind = "seed_backstepping"

    def __init__(self, k1: float = 1.0, k2: float = 1.0, k3: float = 10.0, k4: float = 10.0):
        self._check(k1=k1, k2=k2, k3=k3, k4=k4)
        self.k = (float(k1), float(k2), float(k3), float(k4))

    def native_params(self, model: Model) -> dict[str, Any]:
        return dict(zip(("k1", "k2", "k3", "k4"), self.k, strict=True))

    def errors(self, x: Any) -> np.ndarray:
        """`[e1, e2, e3, e4]` at `x (..., 4)` -> `(..., 4)` (the native controller's
        `errors` computes the same)."""
        x = as_float_array(x, "x")
        if x.shape[-1:] != (4,):
            raise ValueError(f"x must have shape (..., 4), got {x.shape}")
        k1, _, k3, _ = self.k
        e1 = wrap_angle(x[..., 0] - np.pi)
        e3 = wrap_angle(x[..., 1])
        return np.stack([e1, x[..., 2] + k1 * e1, e3, x[..., 3] + k3 * e3], axis=-1)

    def lyapunov(self, x: Any) -> np.ndarray:
        """`V = (e1^2 + e2^2 + e3^2 + e4^2) / 2` at `x (..., 4)` -> `(...)`."""
        return 0.5 * np.sum(self.errors(x) ** 2, axis=-1)


class FlexibleJointBackstepping(NativeController):
    """Full backstepping for Spong's single-link flexible-joint arm (strict-feedback form):
    `I q1'' + m g l sin q1 + k (q1 - q2) = 0`, `J q2'' - k (q1 - q2) = u`, state
    `x = [q1 (link), q2 (motor), q1', q2']`.

    Four steps with `z1 = q1 - r`, `z2 = q1' + c1 z1`, ... give the closed loop `z' = (S -
    diag(c)) z` with `S` skew-symmetric, so `V = |z|^2 / 2` has `V' = -sum c_i z_i^2 < 0`:
    global exponential convergence to `x* = [r, r + (m g l / k) sin r, 0, 0]`
    (see `flexcore::control::backstepping`). `gains = (c1, c2, c3, c4) > 0` (1/s); the plant
    parameters `link_inertia` `I` (kg m^2), `motor_inertia` `J` (kg m^2), `stiffness` `k` (N
    m/rad), `mgl` (N m). `lyapunov(x)`, `errors(x)` (the `z`) and `equilibrium` need no model.
    """

    kind = "flexible_joint_backstepping"

    def __init__(
        self,
        link_inertia: float,
        motor_inertia: float,
        stiffness: float,
        mgl: float,
        gains: Any = (2.0, 2.0, 2.0, 2.0),
        q1_ref: float = 0.0,
    ) -> None:
        g = as_float_array(gains, "gains").reshape(-1)  # Rust checks: 4 entries, each > 0
        plant = {"link_inertia": link_inertia, "motor_inertia": motor_inertia,
                 "stiffness": stiffness, "mgl": mgl}  # fmt: skip
        self._check(**plant, q1_ref=q1_ref)
        self.params = {k: float(v) for k, v in plant.items()}
        self.gains = tuple(float(v) for v in g)
        self.q1_ref = float(q1_ref)
        # Built once: the law needs no model, and `lyapunov`, `errors`, `torque` use it.
        self._native = _flexpy.build_controller(self.kind, self.native_params(None))

    @classmethod
    def from_model(
        cls, model: Model, gains: Any = (2.0, 2.0, 2.0, 2.0), q1_ref: float = 0.0
    ) -> FlexibleJointBackstepping:
        """The design for a single-link flexible-joint `model` (e.g.
        `fa.FlexibleJointArm.single_link(...)`), its parameters read off the model's own
        equations: `I = M[0, 0]`, `J = M[1, 1]`, and from the bias at rest
        `h_0(q) = m g l sin q1 + k (q1 - q2)`: `k = -h_0(0, 1)`, `m g l = h_0(pi/2, pi/2)`.
        Damping and friction are not part of the design (they should be zero)."""
        # Rust checks the model's family first (`flexible_joint_backstepping.model = ...`).
        cls(1.0, 1.0, 1.0, 1.0, gains, q1_ref).build(model)
        m = model.mass_matrix(np.zeros(2))
        zero = np.zeros(2)
        k = -float(model.bias(np.array([0.0, 1.0]), zero)[0])
        mgl = float(model.bias(np.array([math.pi / 2, math.pi / 2]), zero)[0])
        return cls(float(m[0, 0]), float(m[1, 1]), k, mgl, gains, q1_ref)

    def native_params(self, model: Model | None) -> dict[str, Any]:
        return {**self.params, "gains": self.gains, "q1_ref": self.q1_ref}

    @property
    def equilibrium(self) -> np.ndarray:
        """`[r, r + (m g l / k) sin r, 0, 0]`."""
        p = self.params
        r = self.q1_ref
        return np.array([r, r + p["mgl"] / p["stiffness"] * math.sin(r), 0.0, 0.0])

    def errors(self, x: Any) -> np.ndarray:
        """`z (..., 4)` at `x (..., 4)`."""
        return self._native.errors(as_float_array(x, "x"))

    def lyapunov(self, x: Any) -> Any:
        """`V = |z|^2 / 2` at `x (..., 4)` -> `(...)`."""
        return self._native.lyapunov(as_float_array(x, "x"))

    def torque(self, x: Any) -> np.ndarray:
        """The law `u(x)` (N m) at `x (4,)` or `(N, 4)`."""
        return self._native.control(0.0, as_float_array(x, "x"))


__all__ = ["FlexibleJointBackstepping", "SeedBackstepping"]
