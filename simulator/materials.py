"""Material parameters of the limb section (METHOD.md section 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.errors import SimulatorError


def _require_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise SimulatorError(f"{name} must be a finite positive number, got {value!r}")


def _require_poisson(name: str, value: float) -> None:
    if not (math.isfinite(value) and -1.0 < value < 0.5):
        raise SimulatorError(f"{name} must lie in (-1, 0.5), got {value!r}")


def lame_parameters(youngs_modulus_pa: float, poisson_ratio: float) -> tuple[float, float]:
    """μ = E / (2(1 + ν)) and Lamé λ = E ν / ((1 + ν)(1 − 2ν)) (METHOD.md section 6)."""
    mu = youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio))
    lam = youngs_modulus_pa * poisson_ratio / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio))
    return mu, lam


@dataclass(frozen=True)
class Tissue:
    """The oedematous tissue: drained neo-Hookean skeleton saturated with interstitial fluid.

    The constituents are incompressible, so the porosity does not enter the
    balance laws; it bounds the compaction instead (J > 1 − porosity).
    """

    youngs_modulus_pa: float = 25.0e3
    poisson_ratio: float = 0.33
    permeability_m2: float = 15.0e-14
    porosity: float = 0.05
    viscosity_pa_s: float = 1.0e-3

    def __post_init__(self) -> None:
        _require_positive("tissue Young's modulus", self.youngs_modulus_pa)
        _require_poisson("tissue Poisson ratio", self.poisson_ratio)
        _require_positive("tissue permeability", self.permeability_m2)
        _require_positive("interstitial fluid viscosity", self.viscosity_pa_s)
        if not (math.isfinite(self.porosity) and 0.0 < self.porosity < 1.0):
            raise SimulatorError(f"porosity must lie in (0, 1), got {self.porosity!r}")

    @property
    def shear_modulus_pa(self) -> float:
        return lame_parameters(self.youngs_modulus_pa, self.poisson_ratio)[0]

    @property
    def mobility_m2_per_pa_s(self) -> float:
        """Darcy mobility k / η."""
        return self.permeability_m2 / self.viscosity_pa_s


@dataclass(frozen=True)
class Skin:
    """The stiff skin layer at the outer surface; it carries no pore fluid."""

    youngs_modulus_pa: float = 0.25e6
    poisson_ratio: float = 0.49
    thickness_m: float = 1.0e-3

    def __post_init__(self) -> None:
        _require_positive("skin Young's modulus", self.youngs_modulus_pa)
        _require_poisson("skin Poisson ratio", self.poisson_ratio)
        _require_positive("skin thickness", self.thickness_m)
