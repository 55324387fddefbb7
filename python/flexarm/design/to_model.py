"""From a designed link to a native simulation model: `design_to_model`.

`ModalData` (finite-element shapes of a non-uniform link) is converted to
the Rust `ModalParts` fields (`modal_parts_from_design`) and handed to
`flexarm.FlexibleLink.from_modal`, which then simulates, linearizes and rolls out the
designed link like any other model.

Field mapping (design `ModalData` -> Rust `ModalParts`): every integral keeps its name and
meaning (`mass`, `first_moment`, `inertia`, `modal_integral`, `modal_first_moment`,
`modal_mass`, `modal_stiffness`, `centrifugal_stiffness`, `slope_gram`,
`tip_deflection`, `tip_slope`, `frequencies`, `damping_ratio`, `nodes`); the nodal tables
are renamed `node_deflection` -> `node_values` and `node_slope` -> `node_slopes`;
`n_modes` is dropped (Rust takes it from the array lengths). Both sides exclude the concentrated
loads from the integrals (the model adds the hub inertia and the tip payload itself), so the
tip load the shapes were computed with and the payload the model carries may differ: a
payload Monte Carlo reuses one `ModalData` with `model.replace(tip_mass=m)`.

Normalization: the Rust model accepts any scaling of the shapes as long as every integral is
computed with the same shapes. Design's `"mass"` normalization (`phi` in kg^-1/2, unit
modal mass *including* the tip load) therefore gives modal coordinates in m kg^1/2, while the
uniform Rust builder's dimensionless shapes give metres. Physical outputs (`tip_position`,
`tip_angle`, `deformed_shape`, energies) and the natural frequencies do not depend on the
scaling; only the modal coordinates in the state do.

Damping: the Rust model's modal damping is `2 zeta_i sqrt(K_ii Mbar_ii)` with `Mbar` the
modal mass loaded by the model's payload; for the payload the shapes were computed with and mass
normalization, `K = diag(omega^2)` and `Mbar = I`, i.e. `2 zeta_i omega_i`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..flexible import FlexibleLink
from .modal import ModalData

__all__ = ["design_to_model", "modal_parts_from_design"]

_RENAMED = {"node_deflection": "node_values", "node_slope": "node_slopes"}
_DROPPED = ("n_modes",)
_SYMMETRIC = ("modal_mass", "modal_stiffness", "centrifugal_stiffness", "slope_gram")


def modal_parts_from_design(modal: ModalData) -> dict[str, Any]:
    """The Rust `ModalParts` fields (the keys of `flexarm.modal_parts`) of a design
    `ModalData`: fresh C-contiguous `float64` arrays and floats. The
    `(n, n)` matrices are symmetrized (they are symmetric to rounding already; the Rust side
    checks symmetry to 1e-9 relative)."""
    if not isinstance(modal, ModalData):
        raise TypeError(f"modal must be a flexarm.design.ModalData, got {type(modal).__name__}")
    out: dict[str, Any] = {}
    for name, value in modal.to_modal_data_dict().items():
        if name in _DROPPED:
            continue
        out[_RENAMED.get(name, name)] = value
    for name in _SYMMETRIC:
        m = out[name]
        out[name] = np.ascontiguousarray(0.5 * (m + m.T))
    return out


def design_to_model(
    modal: ModalData,
    hub_inertia: float,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    **options: Any,
) -> FlexibleLink:
    """A native `flexarm.FlexibleLink` (one flexible link on an actuated hub) from the
    design `modal` data of the link.

    **Parameters**

    - `modal`: `ModalData`, e.g. from
      `flexarm.design.modal_data` or `LinkDesign.modal_data`; any
      normalization.
    - `hub_inertia`: J_h, kg m^2.
    - `tip_mass`: payload at the tip, kg. Normally the tip load the shapes were computed with
      (then the shapes are the exact clamped-with-payload modes and the modal mass is
      diagonal); any other value is still a valid Ritz model, e.g. for a payload Monte
      Carlo.
    - `tip_inertia`: payload rotary inertia about its centre, kg m^2.
    - `**options`: further `flexarm.FlexibleLink` parameters (`gravity`,
      `hub_friction`, `centrifugal_stiffening`). The modal damping ratios come from
      `modal` (`modal_data(..., damping_ratio=)`).
    """
    if "modal" in options or "modes" in options:
        raise TypeError("the modes come from `modal`; do not pass modal= or modes=")
    if "damping_ratio" in options:
        raise TypeError("damping_ratio comes from `modal` (modal_data(..., damping_ratio=))")
    parts = modal_parts_from_design(modal)
    return FlexibleLink.from_modal(
        parts,
        hub_inertia=float(hub_inertia),
        tip_mass=float(tip_mass),
        tip_inertia=float(tip_inertia),
        modes=modal.n_modes,
        **options,
    )
