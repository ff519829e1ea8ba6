"""Where the chamber-test model is valid: the parameter ranges refused up front, and the
warning when a simulated state leaves the model's validity (METHOD.md sections 1, 2, 6).

The ranges are those of a lower leg under a chamber test (METHOD.md sections 1–2 and the
source-paper parameter set of section 6, widened by an order of magnitude each way); the
pressures are the ones the estimator accepts: a hold is detected only above
``estimator.cycles.INFLATED_PA`` and a recorded pressure above
``estimator.io.si_units.MAX_CHAMBER_PRESSURE_PA`` is refused as impossible. A tissue so
soft that the tube model (METHOD.md eq. 21, without skin) crushes more than two thirds of
the layer under the highest pressure is refused too: beyond, the finite-strain solve does
not converge even with its steps cut (E 1 kPa at 50 mmHg, a predicted drop of 21.7 mm of
the paper's 30-mm layer, stops on the ramp; μ = 1 kPa, 17.1 mm, converges with cuts), and
the squeeze model means nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from estimator.cycles import INFLATED_PA
from estimator.geometry import Geometry
from estimator.io.si_units import MAX_CHAMBER_PRESSURE_PA
from estimator.tube import loaded_radius_eq21, shear_modulus_eq21
from estimator.units import M_PER_MM, PA_PER_MMHG
from simulator.errors import SimulatorError
from simulator.materials import Skin, Tissue
from simulator.protocol import Protocol
from simulator.stepping import History

if TYPE_CHECKING:
    from simulator.simulation import Scenario

MIN_PRESSURE_PA = INFLATED_PA
MAX_PRESSURE_PA = MAX_CHAMBER_PRESSURE_PA
MAX_CRUSHED_SHARE = 2.0 / 3.0  # of the layer R_e − R_0, by the tube model's undrained drop
# Above this share of the tissue volume compacted beyond its fluid content the result is
# outside the model's validity (a sharp load edge alone compacts a few elements beside it).
CLOSED_SHARE_LIMIT = 0.01

# name: (attribute, low, high, SI units per shown unit, shown unit)
TISSUE_RANGES = {
    "tissue Young's modulus E_m": ("youngs_modulus_pa", 1e3, 1e6, 1e3, "kPa"),
    "tissue Poisson ratio ν_m": ("poisson_ratio", 0.0, 0.49, 1.0, ""),
    "tissue permeability k": ("permeability_m2", 1e-17, 1e-10, 1.0, "m²"),
    "tissue porosity": ("porosity", 0.01, 0.95, 1.0, ""),
    "fluid viscosity η": ("viscosity_pa_s", 1e-4, 1e-1, 1.0, "Pa s"),
}
SKIN_RANGES = {
    "skin Young's modulus E_s": ("youngs_modulus_pa", 1e4, 1e8, 1e6, "MPa"),
    "skin Poisson ratio ν_s": ("poisson_ratio", 0.0, 0.499, 1.0, ""),
    "skin thickness": ("thickness_m", 0.1e-3, 5e-3, 1e-3, "mm"),
}


def _within(material: object, ranges: dict[str, tuple[str, float, float, float, str]]) -> None:
    for label, (attribute, low, high, scale, unit) in ranges.items():
        value = float(getattr(material, attribute))
        if not low <= value <= high:
            raise SimulatorError(
                f"the {label} = {value / scale:.4g} {unit} is outside the model's range "
                f"{low / scale:g}–{high / scale:g} {unit}".replace("  ", " ")
            )


def check_pressures(pressures_pa: Sequence[float]) -> None:
    """SimulatorError unless every held pressure lies in the estimator's range."""
    for pressure in pressures_pa:
        if not MIN_PRESSURE_PA <= pressure <= MAX_PRESSURE_PA:
            raise SimulatorError(
                f"a chamber pressure of {pressure / PA_PER_MMHG:.4g} mmHg is outside the range "
                f"the estimator accepts, {MIN_PRESSURE_PA / PA_PER_MMHG:g}–"
                f"{MAX_PRESSURE_PA / PA_PER_MMHG:g} mmHg"
            )


def check_scenario(
    geometry: Geometry, tissue: Tissue, skin: Skin | None, protocol: Protocol | None
) -> None:
    """SimulatorError, with the valid range, for parameters outside the model's range.
    ``protocol`` None: a regimen's loading, whose pressures its chambers check."""
    _within(tissue, TISSUE_RANGES)
    if skin is not None:
        _within(skin, SKIN_RANGES)
    if protocol is not None:
        pressures = [c.pressure_pa for c in protocol.cycles]
        check_pressures(pressures)
        check_crush(geometry, tissue, max(pressures))


def check_crush(geometry: Geometry, tissue: Tissue, highest: float) -> None:
    """SimulatorError when the tube model crushes more than MAX_CRUSHED_SHARE of the layer
    under the pressure ``highest``."""
    layer = geometry.layer_thickness_m
    r_e = loaded_radius_eq21(
        highest, tissue.shear_modulus_pa, geometry.outer_radius_m, geometry.core_radius_m
    )
    drop = geometry.outer_radius_m - r_e
    if drop > MAX_CRUSHED_SHARE * layer:
        lowest_mu = _softest_shear_modulus(highest, geometry)
        raise SimulatorError(
            f"the tissue (μ = {tissue.shear_modulus_pa / 1e3:.3g} kPa) is too soft for "
            f"{highest / PA_PER_MMHG:.0f} mmHg: the tube model predicts an undrained drop of "
            f"{drop / M_PER_MM:.1f} mm, more than two thirds of the {layer / M_PER_MM:.1f}-mm "
            "layer; "
            f"at this pressure and geometry μ must be at least {lowest_mu / 1e3:.3g} kPa"
        )


def _softest_shear_modulus(pressure_pa: float, geometry: Geometry) -> float:
    """The μ at which eq. 21 gives a drop of exactly MAX_CRUSHED_SHARE of the layer."""
    r_e = geometry.outer_radius_m - MAX_CRUSHED_SHARE * geometry.layer_thickness_m
    return float(
        shear_modulus_eq21(pressure_pa, geometry.outer_radius_m, geometry.core_radius_m, r_e)
    )


def compaction_warnings(history: History, scenario: Scenario) -> tuple[str, ...]:
    """A warning when more than CLOSED_SHARE_LIMIT of the tissue volume was compacted beyond
    its fluid content (J < 1 − φ): there the constant-permeability model squeezes out fluid
    the tissue does not hold, and the creep it predicts is too fast. A strain-dependent
    permeability (``Physics(permeability=...)``) closes the pores instead."""
    share, tissue = history.max_closed_share, scenario.tissue
    if share <= CLOSED_SHARE_LIMIT or scenario.physics.strain_dependent:
        return ()
    min_j = history.min_tissue_j
    return (
        f"{100 * share:.1f} % of the tissue was compacted beyond its fluid content "
        f"(J down to {min_j:.3f} < 1 − porosity = {1.0 - tissue.porosity:.3f}): the model "
        "squeezes out more fluid there than the tissue holds, so its creep is too fast; "
        "outside the model's validity",
    )
