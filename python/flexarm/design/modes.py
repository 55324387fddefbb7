"""Finite-element eigenproblems of one link: clamped(-with-tip-load) and hub-pinned.

Boundary conditions (`x = 0` at the joint, `x = L` at the tip):

* **clamped-free / clamped with tip load**: `w(0) = w'(0) = 0`; optional tip mass `m_t` (kg)
  and rotary inertia `J_t` (kg m^2) at `x = L` add `m_t` to the tip-deflection and `J_t`
  to the tip-slope diagonal of the mass matrix.
* **hub-pinned**: the root is pinned on a rotating hub of inertia `J_h` (kg m^2); the hub angle
  `theta` is a DOF and the beam is clamped to the hub, `w_total(x) = x theta + w(x)` with
  `w(0) = w'(0) = 0`. Kinetic energy
  `T = 1/2 J_h thd^2 + 1/2 int rho (x thd + wd)^2 dx + 1/2 m_t (L thd + wd(L))^2
  + 1/2 J_t (thd + wd'(L))^2`; the stiffness only acts on `w`. The rigid-body mode
  (`omega = 0`) is eliminated exactly: for `omega != 0` the hub row gives
  `theta = -m^T w / M_thth`, leaving `(K_ww - omega^2 (M_ww - m m^T / M_thth)) w = 0`.
  `J_h -> infinity` recovers the clamped problem; `J_h = 0` the pinned-free beam.

Frequencies are angular, rad/s. Eigenvectors are mass-normalized with the full mass matrix of the
problem (distributed beam + tip load [+ hub]), and signed so that the elastic tip deflection
`w(L)` is positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .fem import (
    Mesh,
    build_mesh,
    gauss_fields,
    hermite_basis,
    load_vector,
    mass_matrix,
    stiffness_matrix,
)
from .link import LinkProperties

__all__ = [
    "BeamModes",
    "clamped_frequencies",
    "clamped_modes",
    "hub_pinned_frequencies",
    "hub_pinned_modes",
]


@dataclass(frozen=True)
class BeamModes:
    """Finite-element modes of a link.

    **Attributes**

    - `kind`: `"clamped"` or `"hub_pinned"`.
    - `frequencies`: `(n_modes,)` angular natural frequencies, rad/s, ascending (rigid mode of the
      hub-pinned problem excluded).
    - `eigenvalues`: `(n_modes,)` `omega^2`, rad^2/s^2.
    - `vectors`: `(n_dof, n_modes)` nodal eigenvectors of the elastic deflection `w` over all
      `2 n_nodes` DOFs (root DOFs are zero), units kg^-1/2 (mass-normalized).
    - `hub_rotation`: `(n_modes,)` hub angle `theta` per mode (zero for clamped), rad kg^-1/2.
    - `mesh`: the FE mesh.
    - `tip_mass`, `tip_inertia`, `hub_inertia`: the lumped loads used (kg, kg m^2, kg m^2; hub
      inertia is `inf` for the clamped problem).
    """

    kind: str
    frequencies: np.ndarray
    eigenvalues: np.ndarray
    vectors: np.ndarray
    hub_rotation: np.ndarray
    mesh: Mesh
    tip_mass: float
    tip_inertia: float
    hub_inertia: float

    @property
    def nodes(self) -> np.ndarray:
        """(n_nodes,) node abscissae, m."""
        return self.mesh.nodes

    @property
    def node_deflection(self) -> np.ndarray:
        """(n_nodes, n_modes) elastic deflection `w` at the nodes."""
        return self.vectors[0::2]

    @property
    def node_slope(self) -> np.ndarray:
        """(n_nodes, n_modes) elastic slope `w'` at the nodes, 1/m times deflection units."""
        return self.vectors[1::2]

    def deflection(self, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Elastic deflection `w` (or its `derivative`-th x-derivative, 0..2) at `x` (m),
        by Hermite interpolation of the nodal values: (len(x), n_modes)."""
        return hermite_evaluate(self.nodes, self.node_deflection, self.node_slope, x, derivative)

    def total_deflection(self, x: np.ndarray) -> np.ndarray:
        """`x theta + w(x)` at `x` (m): the displacement in the inertial frame,
        (len(x), n_modes)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        return x[:, None] * self.hub_rotation[None, :] + self.deflection(x)


def hermite_evaluate(
    nodes: np.ndarray,
    node_deflection: np.ndarray,
    node_slope: np.ndarray,
    x: np.ndarray,
    derivative: int = 0,
) -> np.ndarray:
    """Cubic Hermite interpolation of nodal deflections `(n_nodes, m)` and slopes
    `(n_nodes, m)` at `x` (m, any 1-D array inside `[nodes[0], nodes[-1]]`); returns
    `(len(x), m)` of the value (`derivative = 0`), slope (1) or curvature (2)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    nodes = np.asarray(nodes, dtype=float)
    wd = np.asarray(node_deflection, dtype=float)
    ws = np.asarray(node_slope, dtype=float)
    if wd.ndim == 1:
        wd, ws = wd[:, None], ws[:, None]
    e = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    h = nodes[e + 1] - nodes[e]
    xi = (x - nodes[e]) / h
    basis = hermite_basis(xi, h)[derivative]  # (len(x), 4)
    ve = np.stack([wd[e], ws[e], wd[e + 1], ws[e + 1]], axis=1)  # (len(x), 4, m)
    return np.einsum("xi,xim->xm", basis, ve)


def _fix_sign(vectors: np.ndarray, tip_index: int, *others: np.ndarray) -> tuple[np.ndarray, ...]:
    tip = vectors[tip_index]
    ref = np.where(
        np.abs(tip) > 1e-12 * np.max(np.abs(vectors), axis=0),
        tip,
        vectors[np.argmax(np.abs(vectors), axis=0), np.arange(vectors.shape[1])],
    )
    sign = np.where(ref < 0, -1.0, 1.0)
    return (vectors * sign, *(o * sign for o in others))


def _system(link: LinkProperties, n_elements: int, n_gauss: int):
    mesh = build_mesh(link.length, n_elements, link.breakpoints, n_gauss)
    rho_g, ei_g = link.rho(mesh.x), link.ei(mesh.x)
    return mesh, rho_g, ei_g, mass_matrix(mesh, rho_g), stiffness_matrix(mesh, ei_g)


def _solve(k: np.ndarray, m: np.ndarray, n_modes: int) -> np.ndarray:
    """Eigenvectors (n, n_modes) of the lowest modes of `K v = lambda M v` (not normalized).

    Solved in the flexibility form `M v = mu K v` for the largest `mu = 1/lambda`. The
    eigenvalues are NOT taken from the solver: on a fine mesh any factorization of `K` breaks
    the exact rigid-body null space of the element matrices at the level `eps |K|`, which costs
    `~eps (n_elements / beta L)^4` relative accuracy on `lambda_1`. Measured on the first
    uniform clamped-free frequency: `eigh(K, M)` 1.6e-5 at 200 elements and 7e-2 at 1600; this
    flexibility form 2.4e-8 and 3e-4. The eigenpairs are therefore recomputed by Rayleigh-Ritz
    on the solver's subspace with element-energy sums (`_refine`), which is stationary and
    free of that cancellation: 5e-12 at 200 elements, 2e-13 at 400, 3e-12 at 1600.
    """
    n = k.shape[0]
    n_modes = min(n_modes, n)
    _, vec = scipy.linalg.eigh(m, k, subset_by_index=[n - n_modes, n - 1])
    return vec[:, ::-1]


def _refine(
    mesh: Mesh,
    rho_g: np.ndarray,
    ei_g: np.ndarray,
    full: np.ndarray,
    theta: np.ndarray,
    hub_inertia: float,
    tip_mass: float,
    tip_inertia: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rayleigh-Ritz refinement of the solver's vectors: the reduced stiffness and mass Gram
    matrices are formed from sums of element energies at the quadrature points (strain
    `int EI w_i'' w_j''`, kinetic `int rho (x th + w)_i (x th + w)_j` + hub + tip terms), which
    involve no cancellation against the rigid-body null space; their small eigenproblem gives the
    eigenvalues (ascending) and mass-normalized, mutually K- and M-orthogonal vectors.
    Returns (lambda, full, theta)."""
    w, _, wpp = gauss_fields(mesh, full)
    disp = mesh.x[..., None] * theta + w
    k_r = np.einsum("eg,egm,egn->mn", mesh.weight * ei_g, wpp, wpp)
    tip_w = mesh.length * theta + full[-2]
    tip_s = theta + full[-1]
    m_r = (
        np.einsum("eg,egm,egn->mn", mesh.weight * rho_g, disp, disp)
        + hub_inertia * np.outer(theta, theta)
        + tip_mass * np.outer(tip_w, tip_w)
        + tip_inertia * np.outer(tip_s, tip_s)
    )
    # Scale to unit diagonal first so the small problem is well conditioned.
    d = 1.0 / np.sqrt(np.diag(m_r))
    lam, rot = scipy.linalg.eigh(k_r * np.outer(d, d), m_r * np.outer(d, d))
    rot = rot * d[:, None]
    return np.maximum(lam, 0.0), full @ rot, theta @ rot


def clamped_modes(
    link: LinkProperties,
    n_modes: int = 4,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    n_elements: int = 200,
    n_gauss: int = 6,
) -> BeamModes:
    """Modes of the link clamped at `x = 0` with an optional tip mass (kg) and tip rotary
    inertia (kg m^2) at `x = L`. `n_elements` ~ 200 gives the first four uniform-beam
    frequencies to ~1e-9 relative (cubic Hermite: error ~ h^4)."""
    mesh, rho_g, ei_g, m, k = _system(link, n_elements, n_gauss)
    nd = mesh.n_dof
    m[nd - 2, nd - 2] += tip_mass
    m[nd - 1, nd - 1] += tip_inertia
    free = np.arange(2, nd)
    vec = _solve(k[np.ix_(free, free)], m[np.ix_(free, free)], n_modes)
    full = np.zeros((nd, vec.shape[1]))
    full[free] = vec
    lam, full, theta = _refine(
        mesh, rho_g, ei_g, full, np.zeros(vec.shape[1]), 0.0, tip_mass, tip_inertia
    )
    (full,) = _fix_sign(full, nd - 2)
    return BeamModes(
        "clamped",
        np.sqrt(lam),
        lam,
        full,
        theta,
        mesh,
        float(tip_mass),
        float(tip_inertia),
        float("inf"),
    )


def hub_pinned_modes(
    link: LinkProperties,
    hub_inertia: float,
    n_modes: int = 4,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    n_elements: int = 200,
    n_gauss: int = 6,
) -> BeamModes:
    """Elastic modes of the link clamped to a rotating hub of inertia `hub_inertia` (kg m^2)
    pinned at `x = 0`, with optional tip mass (kg) and rotary inertia (kg m^2). The rigid
    rotation (omega = 0) is excluded; `frequencies[0]` is the hub-pinned first frequency."""
    if hub_inertia < 0:
        raise ValueError("hub_inertia must be >= 0")
    mesh, rho_g, ei_g, m, k = _system(link, n_elements, n_gauss)
    nd = mesh.n_dof
    length = link.length
    m[nd - 2, nd - 2] += tip_mass
    m[nd - 1, nd - 1] += tip_inertia
    coupling = load_vector(mesh, rho_g * mesh.x)
    coupling[nd - 2] += tip_mass * length
    coupling[nd - 1] += tip_inertia
    m_thth = (
        hub_inertia
        + float(np.sum(mesh.weight * rho_g * mesh.x**2))
        + tip_mass * length**2
        + tip_inertia
    )
    free = np.arange(2, nd)
    c = coupling[free]
    m_eff = m[np.ix_(free, free)] - np.outer(c, c) / m_thth
    vec = _solve(k[np.ix_(free, free)], m_eff, n_modes)
    theta = -(c @ vec) / m_thth
    full = np.zeros((nd, vec.shape[1]))
    full[free] = vec
    lam, full, theta = _refine(mesh, rho_g, ei_g, full, theta, hub_inertia, tip_mass, tip_inertia)
    full, theta = _fix_sign(full, nd - 2, theta)
    return BeamModes(
        "hub_pinned",
        np.sqrt(lam),
        lam,
        full,
        theta,
        mesh,
        float(tip_mass),
        float(tip_inertia),
        float(hub_inertia),
    )


def clamped_frequencies(link: LinkProperties, n_modes: int = 4, **kwargs) -> np.ndarray:
    """(n_modes,) clamped(-with-tip-load) natural frequencies, rad/s; keyword arguments as
    `clamped_modes`."""
    return clamped_modes(link, n_modes, **kwargs).frequencies


def hub_pinned_frequencies(
    link: LinkProperties, hub_inertia: float, n_modes: int = 4, **kwargs
) -> np.ndarray:
    """(n_modes,) hub-pinned elastic natural frequencies, rad/s; keyword arguments as
    `hub_pinned_modes`."""
    return hub_pinned_modes(link, hub_inertia, n_modes, **kwargs).frequencies


def frequency_sensitivity(
    modes: BeamModes, mode: int, drho_g: np.ndarray, dei_g: np.ndarray
) -> np.ndarray:
    """Derivatives `d omega_mode / d p_k` (rad/s per unit p) of a simple eigenvalue for
    parameter perturbations of `rho` and `EI` at the quadrature points, given as arrays
    `(n_params, n_elements, n_gauss)` of `d rho / d p_k` (kg/m) and `d EI / d p_k`
    (N m^2). Lumped tip/hub loads are held fixed. Uses `d lambda = phi^T (dK - lambda dM) phi`
    for the mass-normalized eigenvector, i.e.
    `d lambda = int dEI (w'')^2 dx - lambda int drho (x theta + w)^2 dx`."""
    mesh = modes.mesh
    w, _, wpp = gauss_fields(mesh, modes.vectors[:, mode])
    disp = mesh.x * modes.hub_rotation[mode] + w
    lam = modes.eigenvalues[mode]
    dlam = np.einsum("eg,peg->p", mesh.weight * wpp**2, dei_g) - lam * np.einsum(
        "eg,peg->p", mesh.weight * disp**2, drho_g
    )
    return dlam / (2.0 * modes.frequencies[mode])
