"""Model objects: plain Python descriptions that build their Rust twins.

Every model offers the same protocol (used by `flexarm.rollout`, `flexarm.analysis` and the
CLI): sizes `nq`, `nu`, `nx`, `n_joints`; `mass_matrix(q) (nq, nq)`, `bias(q, qd) (nq,)`,
`input_matrix(q) (nq, nu)`, `forward_dynamics(x, u) (nx,)`, `energy(x) -> (kinetic, potential)`,
`output(x, name)`, exact Jacobians `linearization(x, u) -> (A, B)` and
`output_jacobian(x, name) (ny, nx)`, and names for states, inputs and outputs.

Conventions (docs/design.md): SI units; the first joint angle from the downward vertical,
counterclockwise positive (hanging down 0, upright pi); later joint angles relative to the
previous link's tip tangent; `q = [joint angles, modal coordinates]`, `x = [q, qdot]`.

Output names: `joint`, `tip_position`, `tip_angle`, `reflected_tip`, `point:<alpha>`
(alpha in [-1, 1]); a suffix `:<i>` selects component `i` (`joint:0` is the first joint angle,
`point:0.5:1` the second link's point output).

One module per model family, mirroring `flexcore::model`: `base` (the protocol), `two_link`,
`flexible_link`, `planar_chain`, `flexible_joint`, `modal`. Every parameter is described once,
in Rust (`flexcore::schema`): the classes take their defaults and presets from it and Rust
checks every value; `flexarm._flexpy.schema(kind)` shows it.
"""

from __future__ import annotations

from .base import LinkedModel, Model, native_models, schema_defaults, split_output
from .flexible_joint import ElasticJoint, FlexibleJointArm
from .flexible_link import FlexibleLink, FlexibleLinkParams
from .modal import BOUNDARIES, modal_parts
from .planar_chain import Link, PlanarChain
from .two_link import Acrobot, Pendubot, TwoLinkArm, TwoLinkParams

__all__ = [
    "BOUNDARIES",
    "Acrobot",
    "ElasticJoint",
    "FlexibleJointArm",
    "FlexibleLink",
    "FlexibleLinkParams",
    "Link",
    "LinkedModel",
    "Model",
    "Pendubot",
    "PlanarChain",
    "TwoLinkArm",
    "TwoLinkParams",
    "modal_parts",
    "native_models",
    "schema_defaults",
    "split_output",
]
