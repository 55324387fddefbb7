"""Input-output linearization (`flexcore::control::io_linearization`): `OutputLinearization`
imposes `y'' = v` on an output linear in the coordinates, `y = C q` (joint, tip angle,
reflected tip, `point:<alpha>`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models import Model
from ._gains import Tracking, broadcast, pd_gains


def output_map(model: Model, output: Any, *, seed: int = 0) -> np.ndarray:
    """`C` `(ny, nq)` of an output `y = C q`: a model output name (its Jacobian, checked to be
    constant over random states and free of velocities) or an explicit matrix (as given: its
    shape is checked by Rust when the controller meets the model)."""
    nq = model.nq
    if not isinstance(output, str):
        return np.atleast_2d(np.asarray(output, dtype=float))
    J0 = np.atleast_2d(np.asarray(model.output_jacobian(np.zeros(model.nx), output)))
    rng = np.random.default_rng(seed)
    for _ in range(3):
        x = 0.3 * rng.standard_normal(model.nx)
        J = np.atleast_2d(np.asarray(model.output_jacobian(x, output)))
        if np.max(np.abs(J - J0)) > 1e-9 * max(1.0, np.max(np.abs(J0))):
            raise ParameterError(
                f"output {output!r} is not linear in q: OutputLinearization needs y = C q "
                "(pass an explicit C for its linearization)"
            )
    if np.max(np.abs(J0[:, nq:])) > 0:
        raise ParameterError(f"output {output!r} depends on the velocities")
    return np.ascontiguousarray(J0[:, :nq])


class OutputLinearization(Tracking):
    """`u = (C M^-1 B)^-1 (v + C M^-1 h)` imposes `y'' = v` on `y = C q` exactly, with
    `v = y_r'' + kd (y_r' - y') + kp (y_r - y)`.

    `output`: a model output name linear in `q` (`"tip_angle"`, `"reflected_tip"`,
    `"point:0.7"`, `"joint"`) or a matrix `C` `(nu, nq)`; `reference` a
    `flexarm.references.Reference` over the `nu` outputs (or a set point); `kp` (1/s^2),
    `kd` (1/s). The zero dynamics of `y` evolve freely (`flexarm.analysis.zero_dynamics`): they
    stay bounded for a minimum-phase output (reflected tip, `point(alpha)` with `alpha`
    below the critical value) and diverge for the tip, whose exact causal inversion this is.
    """

    kind = "output_linearization"

    def __init__(self, output: Any, reference: Any, kp: Any, kd: Any) -> None:
        super().__init__(reference, kp, kd)
        self.output = output

    @classmethod
    def from_natural_frequency(
        cls, output: Any, reference: Any, natural_frequency: Any, damping_ratio: float = 1.0,
        n: int = 1,
    ) -> OutputLinearization:  # fmt: skip
        """Outer-loop gains `kp = w^2`, `kd = 2 z w` for `n` outputs."""
        kp, kd = pd_gains(natural_frequency, damping_ratio, n)
        return cls(output, reference, kp, kd)

    def native_params(self, model: Model) -> dict[str, Any]:
        C = output_map(model, self.output)
        n = model.nu
        return {
            "C": C,
            "reference": self.reference.native,
            "kp": broadcast(self.kp, n),
            "kd": broadcast(self.kd, n),
        }


__all__ = ["OutputLinearization", "output_map"]
