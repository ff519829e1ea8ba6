"""The undrained tube limit against the closed-form tube model (METHOD.md eq. 20)."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.tube import shear_modulus_eq20
from estimator.units import PA_PER_MMHG
from simulator.constitutive import FiniteStrain, SmallStrain
from simulator.materials import Tissue
from simulator.spaces import build_spaces
from simulator.stepping import TimeStepper
from tests.simulator.sections import undrained_tube

R_E, R_0 = 0.090, 0.060
TISSUE = Tissue(youngs_modulus_pa=25e3, poisson_ratio=0.33)


def _loaded_radius(formulation, pressure_pa: float) -> float:
    """Outer radius after ramping the pressure on in ten undrained steps."""
    spaces = build_spaces(undrained_tube(R_E, R_0, TISSUE))
    times = np.linspace(0.0, 1.0, 11)
    history = TimeStepper(spaces, formulation).run(times, lambda t: pressure_pa * t)
    return R_E + history.control_u_r_m[-1]


@pytest.mark.parametrize("pressure_mmhg", [50.0, 80.0, 100.0])
def test_finite_model_matches_eq20(pressure_mmhg):
    pressure = pressure_mmhg * PA_PER_MMHG
    r_e = _loaded_radius(FiniteStrain, pressure)
    assert r_e < R_E
    mu = shear_modulus_eq20(pressure, R_E, R_0, r_e)
    assert mu == pytest.approx(TISSUE.shear_modulus_pa, rel=0.01)


def test_linear_model_matches_eq20_at_small_load():
    pressure = 1.0 * PA_PER_MMHG
    r_e = _loaded_radius(SmallStrain, pressure)
    mu = shear_modulus_eq20(pressure, R_E, R_0, r_e)
    assert mu == pytest.approx(TISSUE.shear_modulus_pa, rel=0.01)
