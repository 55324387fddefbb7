"""Reduced modal description of one flexible link (`ModalData`) for the assumed-modes model.

The link deflection in the frame rotating with the joint is `w(x, t) = sum_i phi_i(x) d_i(t)`,
`x` in `[0, L]` from the joint; the shapes `phi_i` are the lowest clamped(-with-tip-load)
finite-element modes (`flexarm.design.modes.clamped_modes`). All integrals below are over
the distributed beam only: concentrated tip/hub masses are **not** included, so the consumer adds
`m_t`, `J_t` (at `x = L`) and the hub inertia itself. They are evaluated by Gauss
quadrature of the FE (cubic Hermite) shapes; with the default six points per element they are exact
for the Hermite interpolant when `rho` is at most linear inside each element (the products
`rho phi_i phi_j` are then polynomials of degree <= 7), and converge at the quadrature order
otherwise.

Normalization (`normalization=`):

* `"mass"` (default): mass-normalized **including the tip load**,
  `int rho phi_i phi_j dx + m_t phi_i(L) phi_j(L) + J_t phi_i'(L) phi_j'(L) = delta_ij` (kg), so
  `phi` has units kg^-1/2 and the modal coordinates `d` have units m kg^1/2; then
  `modal_stiffness = diag(frequencies^2)` (to rounding) and
  `modal_mass = I - m_t tip tip^T - J_t slope slope^T`.
* `"tip"`: `phi_i(L) = 1` (dimensionless shapes, `d_i` in m is the tip deflection of
  mode `i`).

Either way `phi_i(L) > 0`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .fem import gauss_fields, tail_first_moment
from .link import LinkProperties
from .modes import BeamModes, clamped_modes, hermite_evaluate

__all__ = ["ModalData", "hub_beam_matrices", "modal_data", "to_modal_data_dict"]

_ARRAY_FIELDS = {
    "modal_integral": 1,
    "modal_first_moment": 1,
    "modal_mass": 2,
    "modal_stiffness": 2,
    "centrifugal_stiffness": 2,
    "slope_gram": 2,
    "tip_deflection": 1,
    "tip_slope": 1,
    "frequencies": 1,
    "damping_ratio": 1,
    "nodes": 0,
    "node_deflection": 2,
    "node_slope": 2,
}


@dataclass(frozen=True)
class ModalData:
    """Modal data of one flexible link (n = `n_modes`; units for `normalization="mass"`, in
    which `phi` is in kg^-1/2; for `"tip"` drop every kg^-1/2 factor).

    **Attributes**

    - `length`: L, m.
    - `n_modes`: n.
    - `mass`: `int_0^L rho dx`, kg.
    - `first_moment`: `int rho x dx`, kg m (about the joint).
    - `inertia`: `int rho x^2 dx`, kg m^2 (about the joint).
    - `modal_integral`: `(n,)` `int rho phi_i dx`, kg^1/2.
    - `modal_first_moment`: `(n,)` `int rho x phi_i dx`, kg^1/2 m.
    - `modal_mass`: `(n, n)` `int rho phi_i phi_j dx`, dimensionless (kg kg^-1).
    - `modal_stiffness`: `(n, n)` `int EI phi_i'' phi_j'' dx`, 1/s^2 (N m^2 kg^-1 m^-3).
    - `centrifugal_stiffness`: `(n, n)` `int (int_x^L rho(s) s ds) phi_i' phi_j' dx`,
      dimensionless (kg m * kg^-1 m^-2 * m): the centrifugal (axial-force) stiffening per
      unit joint rate squared; `thetadot^2 * centrifugal_stiffness` adds to
      `modal_stiffness` (1/s^2). A tip mass adds `m_t L thetadot^2 int phi_i' phi_j'`
      on top, which the consumer computes (e.g. by quadrature of the nodal Hermite data;
      concentrated masses are not included here).
    - `slope_gram`: `(n, n)` `int phi_i' phi_j' dx`, kg^-1 / m: what a tip mass's centrifugal
      stiffening needs (`m_t L thetadot^2 slope_gram`); the Rust model takes it.
    - `tip_deflection`: `(n,)` `phi_i(L)`, kg^-1/2.
    - `tip_slope`: `(n,)` `phi_i'(L)`, kg^-1/2 / m.
    - `frequencies`: `(n,)` clamped(-with-tip-load) natural frequencies of the shapes, rad/s.
    - `damping_ratio`: `(n,)` modal damping ratios, dimensionless.
    - `nodes`: `(n_nodes,)` FE node abscissae, m (`nodes[0] = 0`, `nodes[-1] = L`).
    - `node_deflection`: `(n_nodes, n)` `phi_i` at the nodes, kg^-1/2.
    - `node_slope`: `(n_nodes, n)` `phi_i'` at the nodes, kg^-1/2 / m.

    The shapes between nodes are the cubic Hermite interpolant of (`node_deflection`,
    `node_slope`) (`shape`), which is exactly the FE shape.
    """

    length: float
    n_modes: int
    mass: float
    first_moment: float
    inertia: float
    modal_integral: np.ndarray
    modal_first_moment: np.ndarray
    modal_mass: np.ndarray
    modal_stiffness: np.ndarray
    centrifugal_stiffness: np.ndarray
    slope_gram: np.ndarray
    tip_deflection: np.ndarray
    tip_slope: np.ndarray
    frequencies: np.ndarray
    damping_ratio: np.ndarray
    nodes: np.ndarray
    node_deflection: np.ndarray
    node_slope: np.ndarray

    def __post_init__(self) -> None:
        n = int(self.n_modes)
        object.__setattr__(self, "n_modes", n)
        for name in ("length", "mass", "first_moment", "inertia"):
            object.__setattr__(self, name, float(getattr(self, name)))
        n_nodes = np.asarray(self.nodes).size
        expected = {1: (n,), 2: (n, n), 0: (n_nodes,)}
        for name, kind in _ARRAY_FIELDS.items():
            arr = np.array(getattr(self, name), dtype=float, order="C")
            want = expected[kind]
            if name in ("node_deflection", "node_slope"):
                want = (n_nodes, n)
            if arr.shape != want:
                raise ValueError(f"ModalData.{name} has shape {arr.shape}, expected {want}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"ModalData.{name} is not finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def shape(self, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Mode shapes `phi_i` (`derivative` 0), slopes (1) or curvatures (2) at `x` (m):
        (len(x), n_modes), by cubic Hermite interpolation of the nodal data."""
        return hermite_evaluate(self.nodes, self.node_deflection, self.node_slope, x, derivative)

    def to_modal_data_dict(self) -> dict[str, object]:
        """Plain-data form for the Rust model (see `to_modal_data_dict`)."""
        return to_modal_data_dict(self)


def to_modal_data_dict(modal: ModalData) -> dict[str, object]:
    """`ModalData` as a plain dict: every array field as a fresh, writable, C-contiguous
    `float64` numpy array with the shapes documented on `ModalData`; `length`,
    `mass`, `first_moment`, `inertia` as `float` and `n_modes` as `int`. This is the
    hand-off the Rust flexible-link model will consume."""
    out: dict[str, object] = {}
    for f in fields(modal):
        v = getattr(modal, f.name)
        out[f.name] = np.array(v, dtype=float, order="C") if isinstance(v, np.ndarray) else v
    return out


def modal_data(
    link: LinkProperties,
    n_modes: int = 4,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    damping_ratio: float | np.ndarray = 0.0,
    normalization: str = "mass",
    n_elements: int = 200,
    n_gauss: int = 6,
) -> ModalData:
    """Compute `ModalData` for `link` from its clamped(-with-tip-load) FE modes.

    **Parameters**

    - `link`: distributed properties.
    - `n_modes`: number of retained modes n.
    - `tip_mass`: m_t at x = L, kg (enters the shapes and frequencies, not the integrals).
    - `tip_inertia`: J_t at x = L, kg m^2 (likewise).
    - `damping_ratio`: scalar or (n,) modal damping ratios.
    - `normalization`: `"mass"` or `"tip"` (see the module docstring).
    - `n_elements`, `n_gauss`: FE discretization.
    """
    modes = clamped_modes(link, n_modes, tip_mass, tip_inertia, n_elements, n_gauss)
    return modal_data_from_modes(link, modes, damping_ratio, normalization)


def modal_data_from_modes(
    link: LinkProperties,
    modes: BeamModes,
    damping_ratio: float | np.ndarray = 0.0,
    normalization: str = "mass",
) -> ModalData:
    """`ModalData` from already computed clamped `modes` of `link`."""
    if modes.kind != "clamped":
        raise ValueError("ModalData shapes come from the clamped problem")
    mesh = modes.mesh
    vec = modes.vectors
    if normalization == "tip":
        vec = vec / vec[-2]
    elif normalization != "mass":
        raise ValueError("normalization must be 'mass' or 'tip'")
    n = vec.shape[1]
    rho_g, ei_g = link.rho(mesh.x), link.ei(mesh.x)
    wr = mesh.weight * rho_g
    w, wp, wpp = gauss_fields(mesh, vec)
    s_g = tail_first_moment(mesh, link.rho)
    zeta = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (n,))
    return ModalData(
        length=link.length,
        n_modes=n,
        mass=np.sum(wr),
        first_moment=np.sum(wr * mesh.x),
        inertia=np.sum(wr * mesh.x**2),
        modal_integral=np.einsum("eg,egm->m", wr, w),
        modal_first_moment=np.einsum("eg,egm->m", wr * mesh.x, w),
        modal_mass=np.einsum("eg,egm,egn->mn", wr, w, w),
        modal_stiffness=np.einsum("eg,egm,egn->mn", mesh.weight * ei_g, wpp, wpp),
        centrifugal_stiffness=np.einsum("eg,egm,egn->mn", mesh.weight * s_g, wp, wp),
        slope_gram=np.einsum("eg,egm,egn->mn", mesh.weight, wp, wp),
        tip_deflection=vec[-2],
        tip_slope=vec[-1],
        frequencies=modes.frequencies,
        damping_ratio=zeta,
        nodes=mesh.nodes,
        node_deflection=vec[0::2],
        node_slope=vec[1::2],
    )


def hub_beam_matrices(
    modal: ModalData, hub_inertia: float, tip_mass: float = 0.0, tip_inertia: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Linearized (about rest, zero joint rate) mass and stiffness matrices of one hub-pinned
    link in the coordinates `q = [theta, d_1..d_n]`, built only from `ModalData`: (n+1, n+1)
    each, SI units. This is what the assumed-modes model reduces to for a single link and serves
    as a consistency check of the hand-off:
    `M = [[J_h + I + m_t L^2 + J_t, (c)^T], [c, modal_mass + m_t t t^T + J_t s s^T]]` with
    `c = modal_first_moment + m_t L t + J_t s` (`t`/`s` = tip deflection/slope),
    `K = blockdiag(0, modal_stiffness)`."""
    n = modal.n_modes
    t, s = modal.tip_deflection, modal.tip_slope
    big_l = modal.length
    m = np.zeros((n + 1, n + 1))
    m[0, 0] = hub_inertia + modal.inertia + tip_mass * big_l**2 + tip_inertia
    c = modal.modal_first_moment + tip_mass * big_l * t + tip_inertia * s
    m[0, 1:] = c
    m[1:, 0] = c
    m[1:, 1:] = modal.modal_mass + tip_mass * np.outer(t, t) + tip_inertia * np.outer(s, s)
    k = np.zeros((n + 1, n + 1))
    k[1:, 1:] = modal.modal_stiffness
    return m, k
