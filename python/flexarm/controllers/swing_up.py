"""Energy swing-up of the Acrobot (`flexcore::control::swing_up`): `EnergySwingUp`, and
`swing_up_and_balance` (the swing-up with a latched LQR catch)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _flexpy
from .._validation import as_float_array, require_finite
from ..errors import ParameterError
from ..linear import lqr_design
from ..models import Model
from ._base import NativeController
from ._gains import real
from .basic import StateFeedback
from .combinators import Switching, quadratic

LEVEL = 600.0
"""`swing_up_and_balance`'s default catch `level`: the LQR takes over when `x~' P x~` is below
it. At 1000 (before) Drake's damped plant was caught at the region's edge where the LQR
saturated at 20 N m cannot hold it (docs/real_arms.md)."""

LEAVE_LEVEL = 2000.0
"""`swing_up_and_balance`'s default `leave_level`: the LQR hands back to the swing-up when
`x~' P x~` exceeds it (a bit over 3 times the default catch level)."""

DM_CONTROL_GAINS: dict[str, Any] = {
    "k1": 12.0,
    "k2": 6.2,
    "k3": 4.0,
    "Q": (10.0, 10.0, 100.0, 10.0),
    "R": 2.2,
    "level": 290.0,
    "leave_level": 30000.0,
}
"""`swing_up_and_balance` keywords for dm_control's acrobot (`fa.Acrobot.dm_control()`, gear
2, `b = 0.05`) with `u_max = 20` (motor units: 40 N m at the elbow): a softer elbow loop (`k1`
1/s^2, `k2` 1/s), pumping `k3` 1/(J s), LQR weights `Q` (shoulder rate 100) and `R`, catch at
`x~' P x~ <= 290`, leave above 30000. With the defaults no start is balanced (the stiff elbow
loop never brings the arm into the catch region); these balance 1019 / 1024 perturbed hanging
starts by 20 s (99.5 %, `tests/test_switching.py`) and 1021 / 1024 of an independent set.
Found by a search over the batch engine; changing any one of `k1, k2, k3, R, level` by 5 %
keeps 91 to 100 % of 128 starts, but a stiffer elbow loop (`k1` above about 13) falls to a
few per cent (docs/real_arms.md)."""


class EnergySwingUp(NativeController):
    """Energy swing-up of the Acrobot (R. Tedrake, *Underactuated Robotics* ch. 3, after Spong
    1995): `E~ = E(x) - E(x_top)`, `v = -k1 wrap(q2) - k2 q2' + k3 q1' E~`, collocated PFL
    `tau = Mbar v + hbar`, `u = clamp(tau, -u_max, u_max)`.

    Defaults are the tested gains on Spong's Acrobot (`k1 = 20 /s^2`, `k2 = 5 /s`, `k3 = 10
    /(J s)`, `u_max = 20 N m`). It only pumps energy; see `swing_up_and_balance` for the
    LQR catch.
    """

    kind = "energy_swing_up"

    def __init__(
        self,
        k1: float = 20.0,
        k2: float = 5.0,
        k3: float = 10.0,
        u_max: float = 20.0,
        q_top: Any = (math.pi, 0.0),
    ) -> None:
        self._check(k1=k1, k2=k2, k3=k3, u_max=u_max)
        self.k1, self.k2, self.k3, self.u_max = float(k1), float(k2), float(k3), float(u_max)
        self.q_top = [float(v) for v in as_float_array(q_top, "q_top").reshape(-1)]

    def native_params(self, model: Model) -> dict[str, Any]:
        return {"q_top": self.q_top, "k1": self.k1, "k2": self.k2, "k3": self.k3,
                "u_max": self.u_max}  # fmt: skip

    def target_energy(self, model: Model) -> float:
        """`E_d = E(q_top, 0)` on `model` (J)."""
        return _flexpy.swing_up_target_energy(model.native, self.q_top)


def swing_up_and_balance(
    model: Model,
    u_max: float = 20.0,
    *,
    k1: float = 20.0,
    k2: float = 5.0,
    k3: float = 10.0,
    Q: Any = (10.0, 10.0, 1.0, 1.0),
    R: Any = 1.0,
    level: float = LEVEL,
    x_top: Any = None,
    leave_level: float | None = LEAVE_LEVEL,
) -> Switching:
    """Energy swing-up (`EnergySwingUp`) switching to LQR balance at the upright, and back to
    the swing-up when the balance is lost.

    Defaults: the gains tested on Spong's Acrobot (`fa.Acrobot.spong1995()`): swing-up `k1 =
    20 /s^2`, `k2 = 5 /s`, `k3 = 10 /(J s)`; both phases limited to `|u| <= u_max = 20 N m`;
    LQR `Q = diag(10, 10, 1, 1)`, `R = 1` on the exact linearization at `x_top = (pi, 0, 0, 0)`
    (the weights of Drake's Acrobot example); the switch happens when `x~' P x~ <= level =
    600` (`LEVEL`), `P` the Riccati solution (a sublevel set of the LQR cost-to-go, angle
    errors wrapped). The switch is recoverable: when `x~' P x~ > leave_level` (default
    `LEAVE_LEVEL = 2000`) while the LQR runs, the swing-up takes over again (a saturated LQR
    caught at the edge of the region can lose the arm; latched, it then spins for ever);
    `leave_level=None` latches. From rest near hanging down (1024 starts within 0.05 of rest)
    this balances within 20 s 1024 / 1024 on Spong's Acrobot and 1021 / 1024 on Drake's
    (`tests/test_switching.py`; with the former catch level 1000: 1015, 1008 latched); the
    defaults do not catch dm_control's acrobot: use `**DM_CONTROL_GAINS` there.

    Returns the `Switching` controller, with the LQR gain `K` and `P` as attributes `.K`, `.P`.
    """
    if (model.nq, model.nu) != (2, 1):
        raise ValueError(
            "swing_up_and_balance needs a two-coordinate arm with one actuated joint (Acrobot "
            f"or Pendubot); the model has nq = {model.nq}, nu = {model.nu}"
        )
    x_top = (
        np.array([math.pi, 0.0, 0.0, 0.0])
        if x_top is None
        else model.check_state(as_float_array(x_top, "x_top"), "x_top")
    )
    a, b = model.linearization(x_top)
    q = as_float_array(Q, "Q")
    q = np.diag(q) if q.ndim == 1 else q
    r = np.atleast_2d(as_float_array(R, "R"))
    if q.shape != (model.nx, model.nx):
        raise ValueError(f"Q must have shape ({model.nx},) or ({model.nx}, {model.nx})")
    if r.shape != (model.nu, model.nu):
        raise ValueError(
            f"R must be a number or have shape ({model.nu}, {model.nu}), got {r.shape}"
        )
    # Checked here: python-control would warn (overflow, invalid value) on non-finite weights
    # before raising its own error (found by tests/test_reliability_controllers.py).
    require_finite(q, "Q")
    require_finite(r, "R")
    k, p, _ = lqr_design(a, b, q, r)
    swing = EnergySwingUp(k1=k1, k2=k2, k3=k3, u_max=u_max, q_top=x_top[: model.nq])
    catch = StateFeedback(k, x_ref=x_top, u_max=u_max, wrap_angles=True)
    leave = None
    if leave_level is not None:
        leave_level = real(leave_level, "leave_level")
        if not leave_level >= level:
            raise ParameterError(
                f"leave_level = {leave_level} is invalid: expected >= level = {level} (the "
                f"region the balance hands back outside of contains the one it takes over in)"
            )
        leave = quadratic(x_top, p, leave_level, wrap_angles=True)
    ctrl = Switching(swing, catch, quadratic(x_top, p, level, wrap_angles=True), leave)
    ctrl.K, ctrl.P = k, p  # type: ignore[attr-defined]
    return ctrl


__all__ = ["DM_CONTROL_GAINS", "EnergySwingUp", "swing_up_and_balance"]
