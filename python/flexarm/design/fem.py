"""Euler-Bernoulli cubic Hermite beam finite elements with Gauss-quadrature element matrices.

Nodal unknowns are `(w_k, w'_k)` at the nodes `x_0 = 0 < x_1 < ... < x_n = L`; global DOF
`2k` is the deflection `w_k` (m) and `2k + 1` the slope `w'_k` (rad). On an element of
length `h` with `xi = (x - x_a) / h` in `[0, 1]` the shape functions are the cubic Hermite
polynomials `N = [1 - 3 xi^2 + 2 xi^3, h (xi - 2 xi^2 + xi^3), 3 xi^2 - 2 xi^3, h (xi^3 - xi^2)]`.

Element matrices are integrated by Gauss-Legendre quadrature of the actual `rho(x)` and
`EI(x)` at the quadrature points, so a variation of the properties inside an element is
integrated (exactly when `rho` is a polynomial of degree <= `2 n_gauss - 7` and `EI` of
degree <= `2 n_gauss - 3`; e.g. a linearly tapered rectangle, `EI ~ t^3`, is exact from
`n_gauss = 3`, and its mass from `n_gauss = 4`).

All assembly routines take values at the quadrature points (arrays of shape
`(n_elements, n_gauss)`) so that they are linear in those values; this gives design
sensitivities for free (see `gauss_fields`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Mesh",
    "build_mesh",
    "gauss_fields",
    "geometric_stiffness",
    "load_vector",
    "mass_matrix",
    "stiffness_matrix",
    "tail_first_moment",
]


def _hermite(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference Hermite functions and their xi-derivatives (h factors NOT applied), (.., 4)."""
    xi = np.asarray(xi, dtype=float)
    n = np.stack(
        [1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3, 3 * xi**2 - 2 * xi**3, xi**3 - xi**2],
        axis=-1,
    )
    dn = np.stack(
        [-6 * xi + 6 * xi**2, 1 - 4 * xi + 3 * xi**2, 6 * xi - 6 * xi**2, 3 * xi**2 - 2 * xi],
        axis=-1,
    )
    ddn = np.stack([-6 + 12 * xi, -4 + 6 * xi, 6 - 12 * xi, 6 * xi - 2], axis=-1)
    return n, dn, ddn


def hermite_basis(xi: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Physical Hermite basis `N`, `dN/dx`, `d2N/dx2` at local coordinates `xi` on
    elements of length `h` (broadcast together); each output has shape `(..., 4)`."""
    n, dn, ddn = _hermite(xi)
    h = np.asarray(h, dtype=float)[..., None]
    scale = np.ones(np.broadcast_shapes(n.shape, h.shape))
    scale = scale * np.array([1.0, 0.0, 1.0, 0.0]) + h * np.array([0.0, 1.0, 0.0, 1.0])
    return n * scale, dn * scale / h, ddn * scale / h**2


@dataclass(frozen=True)
class Mesh:
    """A 1-D beam mesh with its quadrature.

    **Attributes**

    - `nodes`: `(n_nodes,)` node abscissae, m; `nodes[0] = 0`, `nodes[-1] = L`.
    - `x`: `(n_elements, n_gauss)` quadrature abscissae, m.
    - `weight`: `(n_elements, n_gauss)` quadrature weights including the Jacobian `h`, m.
    - `n`, `dn`, `ddn`: `(n_elements, n_gauss, 4)` Hermite basis, its first (1/m) and second (1/m^2)
      x-derivatives at the quadrature points (deflection functions dimensionless, slope
      functions in m).
    """

    nodes: np.ndarray
    x: np.ndarray
    weight: np.ndarray
    n: np.ndarray
    dn: np.ndarray
    ddn: np.ndarray

    @property
    def n_elements(self) -> int:
        return self.nodes.size - 1

    @property
    def n_dof(self) -> int:
        """Number of global DOFs before boundary conditions, `2 n_nodes`."""
        return 2 * self.nodes.size

    @property
    def length(self) -> float:
        return float(self.nodes[-1])

    @property
    def h(self) -> np.ndarray:
        """(n_elements,) element lengths, m."""
        return np.diff(self.nodes)

    def element_dofs(self) -> np.ndarray:
        """(n_elements, 4) global DOF indices of each element."""
        e = np.arange(self.n_elements)[:, None]
        return 2 * e + np.arange(4)[None, :]

    def gather(self, vectors: np.ndarray) -> np.ndarray:
        """Element DOF values of global vector(s) `(n_dof,)` or `(n_dof, m)`; returns
        `(n_elements, 4)` or `(n_elements, 4, m)`."""
        return np.asarray(vectors)[self.element_dofs()]


def build_mesh(
    length: float,
    n_elements: int,
    breakpoints: Sequence[float] = (),
    n_gauss: int = 6,
) -> Mesh:
    """Mesh `[0, length]` (m) with about `n_elements` elements, with element boundaries at
    every breakpoint; each segment between breakpoints gets elements in proportion to its length
    (at least one) and a uniform spacing inside. `n_gauss` Gauss-Legendre points per element."""
    if n_elements < 1 or n_gauss < 2:
        raise ValueError("need n_elements >= 1 and n_gauss >= 2")
    edges = np.unique(np.concatenate([[0.0], np.asarray(breakpoints, float), [float(length)]]))
    seg = np.diff(edges)
    counts = np.maximum(1, np.round(n_elements * seg / length).astype(int))
    parts = [np.linspace(edges[i], edges[i + 1], counts[i] + 1)[:-1] for i in range(seg.size)]
    nodes = np.concatenate(parts + [[float(length)]])
    g, gw = np.polynomial.legendre.leggauss(n_gauss)
    xi = 0.5 * (g + 1.0)
    h = np.diff(nodes)
    x = nodes[:-1, None] + h[:, None] * xi[None, :]
    weight = 0.5 * gw[None, :] * h[:, None]
    n, dn, ddn = hermite_basis(xi[None, :], h[:, None])
    return Mesh(nodes=nodes, x=x, weight=weight, n=n, dn=dn, ddn=ddn)


def _assemble(mesh: Mesh, basis_a: np.ndarray, basis_b: np.ndarray, coef: np.ndarray) -> np.ndarray:
    ke = np.einsum("eg,egi,egj->eij", mesh.weight * coef, basis_a, basis_b)
    out = np.zeros((mesh.n_dof, mesh.n_dof))
    dofs = mesh.element_dofs()
    np.add.at(out, (dofs[:, :, None], dofs[:, None, :]), ke)
    return out


def mass_matrix(mesh: Mesh, rho_g: np.ndarray) -> np.ndarray:
    """Consistent mass matrix `int rho N^T N dx`, (n_dof, n_dof), from `rho` (kg/m) at the
    quadrature points (n_elements, n_gauss)."""
    return _assemble(mesh, mesh.n, mesh.n, rho_g)


def stiffness_matrix(mesh: Mesh, ei_g: np.ndarray) -> np.ndarray:
    """Bending stiffness `int EI N''^T N'' dx`, (n_dof, n_dof), from `EI` (N m^2) at the
    quadrature points."""
    return _assemble(mesh, mesh.ddn, mesh.ddn, ei_g)


def geometric_stiffness(mesh: Mesh, axial_g: np.ndarray) -> np.ndarray:
    """Geometric (axial-force) stiffness `int P N'^T N' dx`, (n_dof, n_dof), from the axial
    force density `P` at the quadrature points."""
    return _assemble(mesh, mesh.dn, mesh.dn, axial_g)


def load_vector(mesh: Mesh, f_g: np.ndarray) -> np.ndarray:
    """Consistent load vector `int f N dx`, (n_dof,), from `f` at the quadrature points."""
    fe = np.einsum("eg,egi->ei", mesh.weight * f_g, mesh.n)
    out = np.zeros(mesh.n_dof)
    np.add.at(out, mesh.element_dofs(), fe)
    return out


def gauss_fields(mesh: Mesh, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Interpolated `w`, `w'`, `w''` at the quadrature points of the global vector(s)
    `(n_dof,)` or `(n_dof, m)`; each output `(n_elements, n_gauss[, m])`."""
    ve = mesh.gather(vectors)
    sub = "egi,ei->eg" if ve.ndim == 2 else "egi,eim->egm"
    return (np.einsum(sub, mesh.n, ve), np.einsum(sub, mesh.dn, ve), np.einsum(sub, mesh.ddn, ve))


def tail_first_moment(
    mesh: Mesh, rho: Callable[[np.ndarray], np.ndarray], n_sub: int = 8
) -> np.ndarray:
    """`S(x) = int_x^L rho(s) s ds` (kg m) at the quadrature points, (n_elements, n_gauss).

    The part inside the element, `int_x^{x_b} rho s ds`, is integrated with its own
    `n_sub`-point Gauss rule on `[x, x_b]`; the elements to the right are summed from their
    own quadrature. Exact for polynomial `rho` of low degree, and never straddles a breakpoint
    because elements do not."""
    xb = mesh.nodes[1:]
    g, gw = np.polynomial.legendre.leggauss(n_sub)
    span = xb[:, None] - mesh.x  # (ne, ng)
    s = mesh.x[..., None] + span[..., None] * 0.5 * (g + 1.0)  # (ne, ng, n_sub)
    inside = np.sum(0.5 * gw * span[..., None] * rho(s) * s, axis=-1)
    per_elem = np.sum(mesh.weight * rho(mesh.x) * mesh.x, axis=1)
    right = np.concatenate([np.cumsum(per_elem[::-1])[::-1][1:], [0.0]])
    return inside + right[:, None]
