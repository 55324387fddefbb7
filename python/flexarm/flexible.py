"""Flexible-link and flexible-joint models: plain Python descriptions of their Rust twins.

```python
import flexarm as fa
link = fa.FlexibleLink(length=1.0, linear_density=1.0, flexural_rigidity=10.0,
                       hub_inertia=0.1, tip_mass=0.1, modes=5)
chain = fa.PlanarChain([fa.Link.flexible(1.0, 1.0, 10.0, modes=2), fa.Link.rigid(1.0, 0.5)],
                       actuated=[True, True])
arm = fa.FlexibleJointArm.single_link(mass=1.0, length=1.0, motor_inertia=0.1, stiffness=50.0)
heavier = [link.replace(tip_mass=m) for m in (0.1, 0.2, 0.4)]   # per-rollout parameter sets
```

Every model is a `flexarm.Model` (dynamics, energies, outputs, exact Jacobians, rollouts) with
`replace(**changes)`, `state_names()`, `modal_frequencies()`, `modal_info()`,
`natural_frequencies()` and `deformed_shape(x, k)`. Conventions (docs/design.md): SI units; angles
from the downward vertical (-y), counterclockwise; later joint angles relative to the previous
link's tip tangent; `q = [joint angles, modal coordinates link by link]`.

Links are uniform Euler-Bernoulli beams described by `length` (m), `linear_density` (kg/m),
`flexural_rigidity` (N m^2), the number of assumed `modes`, the `boundary` condition their
shapes come from (`"clamped_free"`: cantilever; `"clamped_mass"`: cantilever carrying the
link's tip payload, whose shapes diagonalize the loaded modal mass and converge faster with a
payload) and modal `damping_ratio`s; or by explicit modal arrays (`Link.from_modal`,
`FlexibleLink.from_modal`, with the fields of `modal_parts(...)`), e.g. from a finite-element
model of a non-uniform link.

The classes live in `flexarm.models` (one module per family); this module re-exports them so
that `from flexarm.flexible import ...` keeps working.
"""

from __future__ import annotations

from .models.base import LinkedModel as _Flexible
from .models.flexible_joint import ElasticJoint, FlexibleJointArm
from .models.flexible_link import FlexibleLink, FlexibleLinkParams
from .models.modal import BOUNDARIES, modal_parts
from .models.planar_chain import Link, PlanarChain

__all__ = [
    "BOUNDARIES",
    "ElasticJoint",
    "FlexibleJointArm",
    "FlexibleLink",
    "FlexibleLinkParams",
    "Link",
    "PlanarChain",
    "_Flexible",
    "modal_parts",
]
