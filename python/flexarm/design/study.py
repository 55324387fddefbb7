"""A link parametrized by a few thickness values: the design-study model.

`LinkDesign` is a rectangular link of fixed material, length `L` and width `b` whose
thickness `t(x)` (m) is set by `n_control` values `t_k`:

* `profile="linear"`: piecewise-linear through control points `x_k = k L / (n - 1)`
  (hat-function basis, element boundaries at the control points);
* `profile="stepped"`: `n` equal segments of constant thickness `t_k` (steps at
  `k L / n`, element boundaries at the steps);
* `profile="bernstein"`: one polynomial of degree `n - 1`,
  `t(x) = sum_k t_k B_{k,n-1}(x / L)` in the Bernstein basis; the basis is non-negative and
  sums to one, so `t_min <= t_k <= t_max` guarantees `t_min <= t(x) <= t_max` everywhere
  (a low-order polynomial profile whose thickness bounds are simple variable bounds).

`rho(x) = density b t(x)` (kg/m), `EI(x) = E b t(x)^3 / 12` (N m^2). The link sits on a hub of
inertia `hub_inertia` (kg m^2) and carries a payload (`payload_mass` kg,
`payload_inertia` kg m^2) at the tip. The total inertia about the joint is
`J_total = hub_inertia + int rho x^2 dx + payload_mass L^2 + payload_inertia`; mass and link
inertia are linear in the `t_k`.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from .fem import build_mesh
from .link import LinkProperties
from .materials import ALUMINIUM, Material
from .modal import ModalData, modal_data
from .modes import BeamModes, clamped_modes, frequency_sensitivity, hub_pinned_modes

__all__ = ["DesignPoint", "LinkDesign"]

_KINDS = ("hub_pinned", "clamped")


@dataclass(frozen=True)
class DesignPoint:
    """Evaluation of one thickness vector.

    **Attributes**

    - `thickness`: `(n_control,)` control thicknesses, m.
    - `mass`: link mass `int rho`, kg (payload excluded).
    - `link_inertia`: `int rho x^2`, kg m^2 about the joint.
    - `total_inertia`: hub + link + payload inertia about the joint, kg m^2.
    - `clamped_frequencies`: `(n_modes,)` clamped-with-payload frequencies, rad/s.
    - `hub_pinned_frequencies`: `(n_modes,)` hub-pinned (hub inertia, payload) elastic
      frequencies, rad/s.
    """

    thickness: np.ndarray
    mass: float
    link_inertia: float
    total_inertia: float
    clamped_frequencies: np.ndarray
    hub_pinned_frequencies: np.ndarray

    def first_frequency(self, kind: str = "hub_pinned") -> float:
        """First elastic frequency, rad/s, of the `"hub_pinned"` or `"clamped"` problem."""
        if kind not in _KINDS:
            raise ValueError(f"kind must be one of {_KINDS}")
        f = self.hub_pinned_frequencies if kind == "hub_pinned" else self.clamped_frequencies
        return float(f[0])


@dataclass(frozen=True)
class LinkDesign:
    """Rectangular link with a parametrized thickness profile (see the module docstring).

    **Attributes**

    - `length`: L, m.
    - `width`: b, m (constant).
    - `material`: density and Young's modulus.
    - `n_control`: number of thickness parameters.
    - `profile`: `"linear"`, `"stepped"` or `"bernstein"`.
    - `hub_inertia`: J_h, kg m^2.
    - `payload_mass`: tip mass, kg.
    - `payload_inertia`: tip rotary inertia, kg m^2.
    - `nominal_thickness`: thickness of the reference uniform link, m; its total inertia is the
      default inertia target of `flexarm.design.optimize_shape`.
    - `n_elements`: FE elements used in the study. The h^4 error on the first frequency is
      ~1e-9 for a uniform link but larger for strongly tapered ones: for the default
      optimum (15 -> 1 mm) measured 3.4e-6 at 60, 6e-7 at 120 and 4e-8 at 240 elements
      (hub-pinned: 8e-6, 6e-7, 4e-8), far below design differences.
    - `n_gauss`: Gauss points per element (4 integrates `t^3` times the Hermite products
      exactly for a piecewise-linear `t`; 6 is used to be safe).
    """

    length: float = 1.0
    width: float = 0.05
    material: Material = ALUMINIUM
    n_control: int = 5
    profile: str = "linear"
    hub_inertia: float = 0.05
    payload_mass: float = 0.1
    payload_inertia: float = 0.0
    nominal_thickness: float = 5.0e-3
    n_elements: int = 120
    n_gauss: int = 6

    def __post_init__(self) -> None:
        if self.profile not in ("linear", "stepped", "bernstein"):
            raise ValueError("profile must be 'linear', 'stepped' or 'bernstein'")
        if self.n_control < (1 if self.profile == "stepped" else 2):
            raise ValueError("too few control values")

    # --- parametrization ----------------------------------------------------------------------
    @property
    def breakpoints(self) -> np.ndarray:
        """Interior element boundaries forced by the parametrization, m."""
        n = self.n_control
        if self.profile == "linear":
            return np.linspace(0.0, self.length, n)[1:-1]
        if self.profile == "bernstein":
            return np.zeros(0)
        return np.linspace(0.0, self.length, n + 1)[1:-1]

    @property
    def control_points(self) -> np.ndarray:
        """(n_control,) abscissae of the parameters, m: the hat-function nodes (linear), the
        segment mid-points (stepped) or the Greville abscissae `k L / (n - 1)` (bernstein)."""
        n = self.n_control
        if self.profile in ("linear", "bernstein"):
            return np.linspace(0.0, self.length, n)
        return (np.arange(n) + 0.5) * self.length / n

    def basis(self, x: np.ndarray) -> np.ndarray:
        """(n_control, *x.shape) basis functions of the thickness at `x` (m), dimensionless:
        `t(x) = sum_k t_k basis[k](x)`."""
        x = np.asarray(x, dtype=float)
        n = self.n_control
        if self.profile == "linear":
            nodes = np.linspace(0.0, self.length, n)
            eye = np.eye(n)
            return np.stack([np.interp(x, nodes, eye[k]) for k in range(n)])
        if self.profile == "bernstein":
            u = np.clip(x / self.length, 0.0, 1.0)
            deg = n - 1
            return np.stack([comb(deg, k) * u**k * (1.0 - u) ** (deg - k) for k in range(n)])
        edges = np.linspace(0.0, self.length, n + 1)
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n - 1)
        return (idx[None, ...] == np.arange(n).reshape((n,) + (1,) * x.ndim)).astype(float)

    def thickness(self, t: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Thickness profile `t(x)` (m) for control values `t` (n_control,), m."""
        return np.tensordot(np.asarray(t, dtype=float), self.basis(x), axes=1)

    def uniform(self, thickness: float | None = None) -> np.ndarray:
        """(n_control,) control vector of a uniform link (default: `nominal_thickness`), m."""
        th = self.nominal_thickness if thickness is None else float(thickness)
        return np.full(self.n_control, th)

    def link(self, t: np.ndarray) -> LinkProperties:
        """Distributed properties of the link with control thicknesses `t` (m)."""
        t = np.asarray(t, dtype=float).copy()
        dens, modulus, b = self.material.density, self.material.youngs_modulus, self.width

        def rho(x: np.ndarray) -> np.ndarray:
            return dens * b * self.thickness(t, x)

        def ei(x: np.ndarray) -> np.ndarray:
            return modulus * b * self.thickness(t, x) ** 3 / 12.0

        return LinkProperties(
            self.length,
            rho,
            ei,
            tuple(self.breakpoints),
            label=f"{self.profile} t={np.array2string(t, precision=4)}",
        )

    # --- linear functionals -------------------------------------------------------------------
    def _moments(self) -> tuple[np.ndarray, np.ndarray]:
        mesh = build_mesh(self.length, self.n_elements, self.breakpoints, self.n_gauss)
        basis = self.basis(mesh.x)  # (n, ne, ng)
        scale = self.material.density * self.width
        mass = scale * np.einsum("eg,keg->k", mesh.weight, basis)
        inertia = scale * np.einsum("eg,keg->k", mesh.weight * mesh.x**2, basis)
        return mass, inertia

    def mass_coefficients(self) -> np.ndarray:
        """(n_control,) `c` with link mass `= c . t`, kg/m."""
        return self._moments()[0]

    def inertia_coefficients(self) -> np.ndarray:
        """(n_control,) `a` with link inertia about the joint `= a . t`, kg m."""
        return self._moments()[1]

    def lumped_inertia(self) -> float:
        """Hub plus payload inertia about the joint, kg m^2."""
        return self.hub_inertia + self.payload_mass * self.length**2 + self.payload_inertia

    def mass(self, t: np.ndarray) -> float:
        """Link mass, kg."""
        return float(self.mass_coefficients() @ np.asarray(t, dtype=float))

    def link_inertia(self, t: np.ndarray) -> float:
        """Link inertia `int rho x^2` about the joint, kg m^2."""
        return float(self.inertia_coefficients() @ np.asarray(t, dtype=float))

    def total_inertia(self, t: np.ndarray) -> float:
        """Hub + link + payload inertia about the joint, kg m^2."""
        return self.lumped_inertia() + self.link_inertia(t)

    def uniform_for_total_inertia(self, total_inertia: float) -> float:
        """Thickness (m) of the uniform link whose total inertia about the joint is
        `total_inertia` (kg m^2)."""
        link_part = total_inertia - self.lumped_inertia()
        if link_part <= 0:
            raise ValueError("total inertia does not exceed hub + payload inertia")
        return link_part / float(np.sum(self.inertia_coefficients()))

    # --- modes --------------------------------------------------------------------------------
    def modes(
        self,
        t: np.ndarray,
        kind: str = "hub_pinned",
        n_modes: int = 3,
        n_elements: int | None = None,
    ) -> BeamModes:
        """FE modes of the `"hub_pinned"` or `"clamped"` problem (with payload)."""
        ne = self.n_elements if n_elements is None else n_elements
        link = self.link(t)
        if kind == "hub_pinned":
            return hub_pinned_modes(
                link,
                self.hub_inertia,
                n_modes,
                self.payload_mass,
                self.payload_inertia,
                ne,
                self.n_gauss,
            )
        if kind == "clamped":
            return clamped_modes(
                link, n_modes, self.payload_mass, self.payload_inertia, ne, self.n_gauss
            )
        raise ValueError(f"kind must be one of {_KINDS}")

    def first_frequency(self, t: np.ndarray, kind: str = "hub_pinned") -> tuple[float, np.ndarray]:
        """First elastic frequency (rad/s) and its gradient w.r.t. the control thicknesses,
        (n_control,) in rad/s per m, from the exact eigenvalue sensitivity."""
        t = np.asarray(t, dtype=float)
        modes = self.modes(t, kind, n_modes=2)
        x = modes.mesh.x
        basis = self.basis(x)
        tg = np.tensordot(t, basis, axes=1)
        b, dens, modulus = self.width, self.material.density, self.material.youngs_modulus
        drho = dens * b * basis
        dei = modulus * b * tg**2 / 4.0 * basis
        grad = frequency_sensitivity(modes, 0, drho, dei)
        return float(modes.frequencies[0]), grad

    def evaluate(
        self, t: np.ndarray, n_modes: int = 3, n_elements: int | None = None
    ) -> DesignPoint:
        """Mass, inertias and the first `n_modes` clamped and hub-pinned frequencies."""
        t = np.asarray(t, dtype=float).copy()
        return DesignPoint(
            thickness=t,
            mass=self.mass(t),
            link_inertia=self.link_inertia(t),
            total_inertia=self.total_inertia(t),
            clamped_frequencies=self.modes(t, "clamped", n_modes, n_elements).frequencies,
            hub_pinned_frequencies=self.modes(t, "hub_pinned", n_modes, n_elements).frequencies,
        )

    def modal_data(
        self,
        t: np.ndarray,
        n_modes: int = 4,
        damping_ratio: float = 0.0,
        n_elements: int = 200,
        normalization: str = "mass",
    ) -> ModalData:
        """`ModalData` of the link (clamped shapes with the payload as tip load)."""
        return modal_data(
            self.link(t),
            n_modes,
            self.payload_mass,
            self.payload_inertia,
            damping_ratio,
            normalization,
            n_elements,
            self.n_gauss,
        )
