"""Non-uniform Euler-Bernoulli link: distributed properties `rho(x)` and `EI(x)`.

A `LinkProperties` holds the length `L` (m), the linear density `rho(x)` (kg/m) and the
flexural rigidity `EI(x)` (N m^2) as vectorized callables of `x` in `[0, L]` (`x = 0` at
the joint), plus `breakpoints`: interior abscissae where `rho` or `EI` may be discontinuous
(steps). The finite-element mesh always puts element boundaries at the breakpoints, so Gauss
quadrature never straddles a jump.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .materials import Material
from .sections import Profile, RectangularSection, TubularSection, evaluate_profile

__all__ = ["LinkProperties"]

Section = RectangularSection | TubularSection


def _vectorize(f: Callable[[np.ndarray], np.ndarray] | float) -> Callable[[np.ndarray], np.ndarray]:
    def g(x: np.ndarray) -> np.ndarray:
        return evaluate_profile(f, x)

    return g


@dataclass(frozen=True)
class LinkProperties:
    """Distributed properties of one flexible link.

    **Attributes**

    - `length`: L, m.
    - `linear_density`: `rho(x)`, kg/m; vectorized callable (array in, array of same shape out).
    - `flexural_rigidity`: `EI(x)`, N m^2; vectorized callable.
    - `breakpoints`: sorted interior points `0 < x_k < L` (m) where the properties may jump.
    - `label`: free-form description.
    """

    length: float
    linear_density: Callable[[np.ndarray], np.ndarray]
    flexural_rigidity: Callable[[np.ndarray], np.ndarray]
    breakpoints: tuple[float, ...] = ()
    label: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not self.length > 0.0:
            raise ValueError("length must be positive")
        bps = tuple(sorted(float(b) for b in self.breakpoints))
        if any(not (0.0 < b < self.length) for b in bps):
            raise ValueError("breakpoints must lie strictly inside (0, L)")
        object.__setattr__(self, "breakpoints", bps)

    # --- evaluation ---------------------------------------------------------------------------
    def rho(self, x: np.ndarray) -> np.ndarray:
        """Linear density at `x` (m), kg/m, shape of `x`."""
        return evaluate_profile(self.linear_density, x)

    def ei(self, x: np.ndarray) -> np.ndarray:
        """Flexural rigidity at `x` (m), N m^2, shape of `x`."""
        return evaluate_profile(self.flexural_rigidity, x)

    # --- constructors -------------------------------------------------------------------------
    @classmethod
    def uniform(
        cls, length: float, linear_density: float, flexural_rigidity: float
    ) -> LinkProperties:
        """Uniform link: constant `rho` (kg/m) and `EI` (N m^2)."""
        return cls(
            length,
            _vectorize(float(linear_density)),
            _vectorize(float(flexural_rigidity)),
            label="uniform",
        )

    @classmethod
    def from_functions(
        cls,
        length: float,
        linear_density: Callable[[np.ndarray], np.ndarray] | float,
        flexural_rigidity: Callable[[np.ndarray], np.ndarray] | float,
        breakpoints: Sequence[float] = (),
        label: str = "",
    ) -> LinkProperties:
        """Link from arbitrary `rho(x)` (kg/m) and `EI(x)` (N m^2), constants or callables."""
        return cls(
            length,
            _vectorize(linear_density),
            _vectorize(flexural_rigidity),
            tuple(breakpoints),
            label,
        )

    @classmethod
    def from_section(
        cls,
        length: float,
        material: Material,
        section: Section,
        breakpoints: Sequence[float] = (),
        label: str = "",
    ) -> LinkProperties:
        """Link of one material with a varying cross-section: `rho = density A(x)`,
        `EI = E I(x)`."""
        dens, modulus = material.density, material.youngs_modulus

        def rho(x: np.ndarray) -> np.ndarray:
            return dens * section.area(x)

        def ei(x: np.ndarray) -> np.ndarray:
            return modulus * section.second_moment(x)

        return cls(length, rho, ei, tuple(breakpoints), label)

    @classmethod
    def tapered_rectangular(
        cls,
        length: float,
        material: Material,
        width: float,
        thickness_root: float,
        thickness_tip: float,
        width_tip: float | None = None,
    ) -> LinkProperties:
        """Rectangular link with thickness (and optionally width) varying linearly from the root
        (`x = 0`) to the tip (`x = L`); all dimensions in m. `thickness_tip = 0` is the
        sharp wedge."""
        b0 = float(width)
        b1 = b0 if width_tip is None else float(width_tip)
        t0, t1 = float(thickness_root), float(thickness_tip)

        def lin(a: float, c: float) -> Profile:
            return lambda x: a + (c - a) * np.asarray(x, dtype=float) / length

        sec = RectangularSection(width=lin(b0, b1), thickness=lin(t0, t1))
        return cls.from_section(length, material, sec, label=f"tapered t {t0:g}->{t1:g} m")

    @classmethod
    def tapered_tube(
        cls,
        length: float,
        material: Material,
        diameter_root: float,
        diameter_tip: float,
        wall_root: float,
        wall_tip: float | None = None,
    ) -> LinkProperties:
        """Tube whose outer diameter and wall thickness vary linearly from root to tip (m)."""
        w1 = wall_root if wall_tip is None else wall_tip

        def lin(a: float, c: float) -> Profile:
            return lambda x: a + (c - a) * np.asarray(x, dtype=float) / length

        sec = TubularSection(lin(diameter_root, diameter_tip), lin(wall_root, w1))
        return cls.from_section(length, material, sec, label="tapered tube")

    @classmethod
    def stepped(
        cls,
        segment_lengths: Sequence[float],
        linear_densities: Sequence[float],
        flexural_rigidities: Sequence[float],
    ) -> LinkProperties:
        """Piecewise-constant (stepped) link: segment `k` (from the root) has length
        `segment_lengths[k]` (m), `rho_k` (kg/m) and `EI_k` (N m^2). Element boundaries
        are placed at the steps."""
        lengths = np.asarray(segment_lengths, dtype=float)
        rhos = np.asarray(linear_densities, dtype=float)
        eis = np.asarray(flexural_rigidities, dtype=float)
        if not (lengths.ndim == 1 and lengths.shape == rhos.shape == eis.shape and lengths.size):
            raise ValueError("segment arrays must be 1-D of equal, non-zero length")
        if np.any(lengths <= 0) or np.any(rhos <= 0) or np.any(eis <= 0):
            raise ValueError("segment lengths, densities and rigidities must be positive")
        edges = np.concatenate([[0.0], np.cumsum(lengths)])
        total = float(edges[-1])

        def pick(values: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
            def f(x: np.ndarray) -> np.ndarray:
                idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, values.size - 1)
                return values[idx]

            return f

        return cls(total, pick(rhos), pick(eis), tuple(edges[1:-1]), label="stepped")

    @classmethod
    def stepped_sections(
        cls, segment_lengths: Sequence[float], material: Material, sections: Sequence[Section]
    ) -> LinkProperties:
        """Stepped link of one material whose segment `k` has the (constant) `sections[k]`."""
        x0 = np.zeros(1)
        rhos = [material.density * float(s.area(x0)[0]) for s in sections]
        eis = [material.youngs_modulus * float(s.second_moment(x0)[0]) for s in sections]
        return cls.stepped(segment_lengths, rhos, eis)
