"""Observer-based output feedback: a Luenberger observer with gains from python-control."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validation import as_float_array, require_finite
from ..models import Model
from ._base import NativeController
from .basic import wrap_flags

if TYPE_CHECKING:
    import control


def _matrix(value: Any, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    arr = np.atleast_2d(as_float_array(value, name))
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 2-D, got shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    require_finite(arr, name)
    return np.ascontiguousarray(arr)


def observer_gain(
    sys: control.StateSpace,
    *,
    poles: Any = None,
    QN: Any = None,
    RN: Any = None,
    G: Any = None,
) -> np.ndarray:
    """Observer gain `L (n, ny)` for `sys = (A, B, C)`: pole placement of `A - L C` at `poles`
    (`control.place` on the dual pair `(A', C')`), or else the steady-state Kalman gain
    (`control.lqe(A, G, C, QN, RN)`, `G` defaults to the identity, `QN` to `I (n, n)`, `RN`
    to `I (ny, ny)`)."""
    import control  # deferred: python-control takes about a second to import

    a, c = np.asarray(sys.A, dtype=float), np.asarray(sys.C, dtype=float)
    n, ny = a.shape[0], c.shape[0]
    if poles is not None:
        p = np.atleast_1d(np.asarray(poles))
        if p.shape != (n,):
            raise ValueError(f"poles must have {n} entries (one per observer state), got {p.shape}")
        return np.ascontiguousarray(np.asarray(control.place(a.T, c.T, p), dtype=float).T)
    g = np.eye(n) if G is None else _matrix(G, "G")
    qn = np.eye(g.shape[1]) if QN is None else _matrix(QN, "QN")
    rn = np.eye(ny) if RN is None else _matrix(RN, "RN")
    gain, _, _ = control.lqe(a, g, c, qn, rn)
    return np.ascontiguousarray(np.asarray(gain, dtype=float))


class LuenbergerObserver(NativeController):
    """Output feedback through a Luenberger observer, all in deviation coordinates:

    ```
    y     = C_meas (x - x_op) + noise              measured once per control period
    u     = clamp(u_op - K xhat, u_min, u_max)     held over the period
    xhat' = A xhat + B (u - u_op) + L (y - C xhat)
    ```

    The observer model `(A (n, n), B (n, nu), C (ny, n))` may be smaller than the plant (a
    rigid or truncated model of a flexible arm): `C_meas (ny, nx)` maps the plant state to the
    measurements (default `C`, for a full-order observer). `K (nu, n)` is the state-feedback
    gain on the estimate, `L (n, ny)` the observer gain (`observer_gain`). The observer is
    integrated exactly over each period `period` (s), which must be the rollout's `control_every
    * dt`. Noise: `noise_std (ny,)` times a Gaussian that is a pure function of `(seed,
    rollout, control step, output)`, so a batch is reproducible for any thread count.
    `wrap_angles=True` wraps the plant's joint-angle deviations to [-pi, pi).
    """

    kind = "luenberger_observer"

    def __init__(
        self,
        A: Any,
        B: Any,
        C: Any,
        L: Any,
        K: Any,
        *,
        period: float,
        C_meas: Any = None,
        x_op: Any = None,
        u_op: Any = None,
        xhat0: Any = None,
        u_max: Any = None,
        u_min: Any = None,
        noise_std: Any = 0.0,
        seed: int = 0,
        wrap_angles: bool = False,
    ) -> None:
        # Shapes only are normalised here (a vector `L` is a column); Rust checks the ranks,
        # the sizes against each other and the values when the observer is built, the plant's
        # sizes when it meets the model, and the types, seed and period now.
        self.A = np.atleast_2d(as_float_array(A, "A"))
        self.B = np.atleast_2d(as_float_array(B, "B"))
        self.C = np.atleast_2d(as_float_array(C, "C"))
        l_arr = as_float_array(L, "L")
        self.L = l_arr.reshape(-1, 1) if l_arr.ndim == 1 else l_arr
        self.K = np.atleast_2d(as_float_array(K, "K"))
        self.C_meas = None if C_meas is None else np.atleast_2d(as_float_array(C_meas, "C_meas"))
        n, nu, ny = self.A.shape[0], self.B.shape[-1], self.C.shape[0]
        self.x_op = None if x_op is None else as_float_array(x_op, "x_op").reshape(-1)
        self.u_op = np.zeros(nu) if u_op is None else as_float_array(u_op, "u_op").reshape(-1)
        self.xhat0 = np.zeros(n) if xhat0 is None else as_float_array(xhat0, "xhat0").reshape(-1)
        self.u_max, self.u_min = u_max, u_min
        self.noise_std = as_float_array(noise_std, "noise_std").reshape(-1) * np.ones(ny)
        self._check(A=self.A, B=self.B, C=self.C, L=self.L, K=self.K, u_op=self.u_op,
                    xhat0=self.xhat0, seed=seed, period=period, u_max=u_max,
                    u_min=u_min)  # fmt: skip
        self.seed = int(seed)
        self.period = float(period)
        self.wrap_angles = bool(wrap_angles)

    @property
    def n(self) -> int:
        """Observer state size."""
        return self.A.shape[0]

    @classmethod
    def from_statespace(
        cls,
        sys: control.StateSpace,
        plant: Model,
        K: Any,
        *,
        period: float,
        x_op: Any,
        u_op: Any = None,
        outputs: Sequence[str] | None = None,
        poles: Any = None,
        QN: Any = None,
        RN: Any = None,
        G: Any = None,
        **kwargs: Any,
    ) -> LuenbergerObserver:
        """An observer on the model `sys` (a `control.StateSpace` in deviation coordinates,
        e.g. `fa.linearize(model, x_op, outputs=[...])`) running on `plant`.

        `L` from `observer_gain(sys, poles=..., QN=..., RN=..., G=...)`; `x_op (plant nx,)` the
        plant's operating point. The plant measurement matrix `C_meas` is `sys.C` when the plant
        has the observer's size, else the stack of `plant.output_jacobian(x_op, name)` over
        `outputs` (the names `sys` was linearized with; required then). Other keyword
        arguments go to the constructor."""
        a, b, c = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C))
        gain = observer_gain(sys, poles=poles, QN=QN, RN=RN, G=G)
        x_op = plant.check_state(x_op, "x_op")
        if outputs is not None:
            c_meas = np.vstack([np.atleast_2d(plant.output_jacobian(x_op, o)) for o in outputs])
        elif plant.nx == a.shape[0]:
            c_meas = c
        else:
            raise ValueError(
                f"the observer has {a.shape[0]} states and the plant {plant.nx}: pass "
                "outputs=[...] (the output names of sys) to build the plant's measurement matrix"
            )
        return cls(a, b, c, gain, K, period=period, C_meas=c_meas, x_op=x_op, u_op=u_op, **kwargs)

    def check_period(self, period: float) -> None:
        # The observer is discretized exactly over `self.period`: run at another control
        # period it would integrate the wrong interval, silently.
        if abs(period - self.period) > 1e-9 * self.period:
            raise ValueError(
                f"period = {self.period!r} is invalid: the observer is discretized over its "
                f"period, which must equal the rollout's control period control_every * dt = "
                f"{period!r}"
            )

    def native_params(self, model: Model) -> dict[str, Any]:
        nx, nu = model.nx, model.nu
        return {
            "nx": nx,
            "nu": nu,
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "L": self.L,
            "C_meas": self.C if self.C_meas is None else self.C_meas,
            "K": self.K,
            "x_op": np.zeros(nx) if self.x_op is None else self.x_op,
            "u_op": self.u_op,
            "wrap": wrap_flags(model, self.wrap_angles),
            "xhat0": self.xhat0,
            "u_min": self.u_min,
            "u_max": self.u_max,
            "noise_std": self.noise_std,
            "seed": self.seed,
            "period": self.period,
        }


Observer = LuenbergerObserver

__all__ = ["LuenbergerObserver", "Observer", "observer_gain"]
