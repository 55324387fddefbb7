"""Shape optimization: maximize the first structural frequency at fixed total inertia.

The seed's design question: shape the link for low mass, low inertia about the joint and a high
first structural frequency while the total inertia is held fixed. `optimize_shape` solves

```
maximize    omega_1(t)                       (hub-pinned or clamped, with payload)
subject to  J_total(t) = J_target            (equality; linear in t)
            m_min <= mass(t) <= m_max        (optional; linear)
            t_min <= t_k <= t_max            (bounds)
```

with SciPy's SLSQP (default) or trust-constr, using the exact eigenvalue gradient
(`LinkDesign.first_frequency`). Variables are scaled by the thickness of the uniform link of
the same total inertia, which is the starting point and the reference of the reported gain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import LinearConstraint, OptimizeResult, minimize

from .study import DesignPoint, LinkDesign

__all__ = ["ShapeOptimum", "optimize_shape"]


@dataclass(frozen=True)
class ShapeOptimum:
    """Result of `optimize_shape`.

    **Attributes**

    - `design`: the parametrized link.
    - `objective`: `"hub_pinned"` or `"clamped"`.
    - `target_inertia`: the imposed total inertia about the joint, kg m^2.
    - `thickness`: `(n_control,)` optimal control thicknesses, m.
    - `uniform_thickness`: thickness of the uniform link of the same total inertia, m.
    - `optimum`: evaluation of the optimal link.
    - `uniform`: evaluation of the uniform link of equal total inertia.
    - `gain`: `omega_1(optimum) / omega_1(uniform) - 1` for the chosen objective.
    - `inertia_error`: `|J_total(optimum) - target| / target`.
    - `result`: the raw `scipy.optimize.OptimizeResult`.
    """

    design: LinkDesign
    objective: str
    target_inertia: float
    thickness: np.ndarray
    uniform_thickness: float
    optimum: DesignPoint
    uniform: DesignPoint
    gain: float
    inertia_error: float
    result: OptimizeResult

    @property
    def first_frequency(self) -> float:
        """Optimal first frequency of the chosen objective, rad/s."""
        return self.optimum.first_frequency(self.objective)

    @property
    def uniform_first_frequency(self) -> float:
        """First frequency of the uniform link of equal inertia, rad/s."""
        return self.uniform.first_frequency(self.objective)


def optimize_shape(
    design: LinkDesign,
    objective: str = "hub_pinned",
    total_inertia: float | None = None,
    thickness_bounds: tuple[float, float] = (1.0e-3, 15.0e-3),
    max_mass: float | None = None,
    min_mass: float | None = None,
    method: str = "SLSQP",
    maxiter: int = 300,
    tol: float = 1e-12,
    n_modes: int = 3,
) -> ShapeOptimum:
    """Maximize the first `objective` frequency of `design` at fixed total joint inertia.

    **Parameters**

    - `design`: the parametrized link (material, width, length, hub, payload, profile).
    - `objective`: `"hub_pinned"` (hub of inertia `design.hub_inertia`) or `"clamped"`.
    - `total_inertia`: target hub + link + payload inertia about the joint, kg m^2 (default:
      that of the uniform link of `design.nominal_thickness`).
    - `thickness_bounds`: `(t_min, t_max)` on every control thickness, m.
    - `max_mass`, `min_mass`: optional bounds on the link mass, kg.
    - `method`: `"SLSQP"` or `"trust-constr"`.
    - `maxiter`, `tol`: optimizer controls.
    - `n_modes`: frequencies reported in the two `DesignPoint` evaluations.

    **Returns**

    `ShapeOptimum`. Raises `RuntimeError` if the optimizer fails or the inertia
    constraint is violated by more than 1e-9 relative.
    """
    if objective not in ("hub_pinned", "clamped"):
        raise ValueError("objective must be 'hub_pinned' or 'clamped'")
    target = design.total_inertia(design.uniform()) if total_inertia is None else total_inertia
    t_u = design.uniform_for_total_inertia(target)
    t_min, t_max = thickness_bounds
    if not (0 < t_min <= t_u <= t_max):
        raise ValueError(f"uniform thickness {t_u:.4g} m of equal inertia is outside the bounds")
    n = design.n_control
    a = design.inertia_coefficients() * t_u  # link inertia = a . z
    c = design.mass_coefficients() * t_u  # mass = c . z
    link_target = target - design.lumped_inertia()
    m_u = float(np.sum(c))
    f_u = design.first_frequency(np.full(n, t_u), objective)[0]

    def fun(z: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = design.first_frequency(z * t_u, objective)
        return -f / f_u, -g * t_u / f_u

    bounds = [(t_min / t_u, t_max / t_u)] * n
    z0 = np.ones(n)
    if method == "SLSQP":
        cons = [
            {
                "type": "eq",
                "fun": lambda z: a @ z / link_target - 1.0,
                "jac": lambda z: a / link_target,
            }
        ]
        if max_mass is not None:
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda z: (max_mass - c @ z) / m_u,
                    "jac": lambda z: -c / m_u,
                }
            )
        if min_mass is not None:
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda z: (c @ z - min_mass) / m_u,
                    "jac": lambda z: c / m_u,
                }
            )
        res = minimize(
            fun,
            z0,
            jac=True,
            method="SLSQP",
            bounds=bounds,
            constraints=cons,
            options={"maxiter": maxiter, "ftol": tol},
        )
    elif method == "trust-constr":
        cons = [LinearConstraint(a[None, :] / link_target, 1.0, 1.0)]
        if max_mass is not None or min_mass is not None:
            lo = -np.inf if min_mass is None else min_mass / m_u
            hi = np.inf if max_mass is None else max_mass / m_u
            cons.append(LinearConstraint(c[None, :] / m_u, lo, hi))
        res = minimize(
            fun,
            z0,
            jac=True,
            method="trust-constr",
            bounds=bounds,
            constraints=cons,
            options={"maxiter": maxiter, "gtol": tol, "xtol": tol},
        )
    else:
        raise ValueError("method must be 'SLSQP' or 'trust-constr'")
    if not res.success:
        raise RuntimeError(f"shape optimization failed: {res.message}")
    t_opt = np.clip(res.x, t_min / t_u, t_max / t_u) * t_u
    opt = design.evaluate(t_opt, n_modes)
    uni = design.evaluate(np.full(n, t_u), n_modes)
    err = abs(opt.total_inertia - target) / target
    if err > 1e-9:
        raise RuntimeError(f"inertia constraint violated by {err:.3g} (relative)")
    gain = opt.first_frequency(objective) / uni.first_frequency(objective) - 1.0
    return ShapeOptimum(
        design, objective, float(target), t_opt, float(t_u), opt, uni, float(gain), float(err), res
    )
