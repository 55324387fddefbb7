"""Integral action (`flexcore::control::integral`): `LQI`, state feedback with an integrator
on a regulated output and conditional-integration anti-windup."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array
from ..models import Model
from ._base import NativeController


class LQI(NativeController):
    """`u = clamp(u_ff - K (x - x_ref) - Ki z, u_min, u_max)`, `z' = C x - reference`.

    `K` `(nu, nx)` (N m per state unit), `Ki` `(nu, ny)` (N m per output unit and s), `C`
    `(ny, nx)` the regulated outputs (e.g. a row of `model.output_jacobian`), `reference`
    `(ny,)` their set point, `x_ref` `(nx,)`, `u_ff` `(nu,)` (N m); torque limits `u_max`
    (`u_min` defaults to `-u_max`). The integrator advances on the control grid and, with
    `anti_windup="clamp"`, skips updates that push a saturated input further out. A constant
    input disturbance then leaves no steady error on `C x`. `LQI.design` computes `K, Ki` by
    LQR on the augmented linearization.
    """

    kind = "lqi"

    def __init__(
        self,
        K: Any,
        Ki: Any,
        C: Any,
        reference: Any,
        x_ref: Any = None,
        u_ff: Any = None,
        u_max: Any = None,
        u_min: Any = None,
        anti_windup: str = "clamp",
    ) -> None:
        self.K = np.atleast_2d(as_float_array(K, "K"))
        self.Ki = np.atleast_2d(as_float_array(Ki, "Ki"))
        self.C = np.atleast_2d(as_float_array(C, "C"))
        self.reference = as_float_array(reference, "reference").reshape(-1)
        self.x_ref = None if x_ref is None else as_float_array(x_ref, "x_ref").reshape(-1)
        self.u_ff = None if u_ff is None else as_float_array(u_ff, "u_ff").reshape(-1)
        self.u_max = u_max
        self.u_min = u_min
        self.anti_windup = anti_windup
        # Rust checks the values now, the sizes against the model when it meets one.
        self._check(K=self.K, Ki=self.Ki, C=self.C, reference=self.reference, x_ref=self.x_ref,
                    u_ff=self.u_ff, u_max=u_max, u_min=u_min, anti_windup=anti_windup)  # fmt: skip

    @classmethod
    def design(
        cls,
        model: Model,
        C: Any,
        reference: Any,
        *,
        x_eq: Any = None,
        Q: Any = None,
        R: Any = None,
        Qi: Any = None,
        **kwargs: Any,
    ) -> LQI:
        """LQR on the linearization at `x_eq` (default rest at zero) augmented with the
        integrators `z' = C x`: `[K, Ki] = lqr([[A, 0], [C, 0]], [[B], [0]], diag(Q, Qi), R)`
        (`Q` `(nx, nx)` or `(nx,)`, default identity; `Qi` `(ny, ny)` or `(ny,)`, default
        identity; `R` default identity). Other keyword arguments go to the constructor."""
        import control

        x_eq = np.zeros(model.nx) if x_eq is None else np.asarray(x_eq, dtype=float)
        A, B = (np.asarray(m, dtype=float) for m in model.linearization(x_eq, np.zeros(model.nu)))
        C = np.atleast_2d(np.asarray(C, dtype=float))
        ny, nx, nu = C.shape[0], model.nx, model.nu
        Aa = np.block([[A, np.zeros((nx, ny))], [C, np.zeros((ny, ny))]])
        Ba = np.vstack([B, np.zeros((ny, nu))])

        def weight(w: Any, n: int) -> np.ndarray:
            w = np.eye(n) if w is None else np.asarray(w, dtype=float)
            return np.diag(w) if w.ndim == 1 else w

        Qa = np.block([[weight(Q, nx), np.zeros((nx, ny))], [np.zeros((ny, nx)), weight(Qi, ny)]])
        Ka, _, _ = control.lqr(Aa, Ba, Qa, np.atleast_2d(weight(R, nu)))
        Ka = np.asarray(Ka)
        return cls(Ka[:, :nx], Ka[:, nx:], C, reference, x_ref=x_eq, **kwargs)

    def native_params(self, model: Model) -> dict[str, Any]:
        return {
            "K": self.K, "Ki": self.Ki, "C": self.C, "reference": self.reference,
            "x_ref": self.x_ref, "u_ff": self.u_ff, "u_max": self.u_max, "u_min": self.u_min,
            "anti_windup": self.anti_windup,
        }  # fmt: skip


__all__ = ["LQI"]
