"""Isotropic link materials (density and Young's modulus, SI units)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ALUMINIUM", "STEEL", "Material"]


@dataclass(frozen=True)
class Material:
    """A homogeneous, linear-elastic link material.

    **Attributes**

    - `density`: mass density, kg/m^3.
    - `youngs_modulus`: Young's modulus E, Pa (N/m^2).
    - `name`: free-form label used in reports and plots.
    """

    density: float
    youngs_modulus: float
    name: str = ""

    def __post_init__(self) -> None:
        if not (self.density > 0.0 and self.youngs_modulus > 0.0):
            raise ValueError("density and youngs_modulus must be positive")


#: Aluminium alloy (6061-T6 class): 2700 kg/m^3, 70 GPa.
ALUMINIUM = Material(density=2700.0, youngs_modulus=70.0e9, name="aluminium")
#: Structural steel: 7850 kg/m^3, 210 GPa.
STEEL = Material(density=7850.0, youngs_modulus=210.0e9, name="steel")
