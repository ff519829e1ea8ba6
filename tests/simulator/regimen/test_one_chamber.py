"""The chamber test is the one-chamber case of the regimen's loading: the same curves, to
round-off, as the section driven by one pressure on every loaded facet."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.geometry import Geometry
from estimator.units import PA_PER_MMHG
from simulator.constitutive import FORMULATIONS
from simulator.protocol import Cycle, Protocol, TimeSteps
from simulator.regimen import Chamber, Regimen
from simulator.section import chamber_section
from simulator.simulation import Scenario, simulate
from simulator.spaces import build_spaces
from simulator.stepping import TimeStepper

GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)
STEPS = TimeSteps(max_s=8.0)


def one_pressure_run(scenario: Scenario, period_s: float | None = None):
    """The section driven as before loadings existed: the protocol's P(t) on every loaded
    facet (``period_s``: the period its Newton predictor may use, as a regimen's does)."""
    g = scenario.geometry
    section = chamber_section(
        outer_radius_m=g.outer_radius_m,
        core_radius_m=g.core_radius_m,
        loaded_half_length_m=g.loaded_half_length_m,
        drainage_length_m=g.drainage_length_m,
        tissue=scenario.tissue,
        skin=scenario.skin,
        mesh=scenario.mesh,
    )
    stepper = TimeStepper(build_spaces(section), FORMULATIONS[scenario.model])
    protocol = scenario.protocol
    times = protocol.step_times(scenario.time_steps)

    def pressure(t: float) -> float:
        return float(protocol.pressure_pa(np.asarray(t)))

    return stepper.run(times, pressure, period_s=period_s)


def assert_same_curves(result, history) -> None:
    np.testing.assert_array_equal(result.t_s, history.t_s)
    scale = np.abs(history.control_u_r_m).max()
    np.testing.assert_allclose(result.u_r_m, history.control_u_r_m, rtol=0, atol=1e-12 * scale)
    out = 2.0 * np.pi * np.array(history.outflow_m3)
    np.testing.assert_allclose(result.outflow_m3, out, rtol=0, atol=1e-12 * np.abs(out).max())


@pytest.mark.parametrize("model", ["linear", "finite"])
def test_the_chamber_test_runs_through_the_loading_as_before(model):
    protocol = Protocol.standard((50.0, 100.0), hold_s=90.0, pause_s=20.0)
    scenario = Scenario(GEOMETRY, protocol=protocol, model=model, mesh="coarse", time_steps=STEPS)
    result = simulate(scenario)
    assert scenario.loading.n_chambers == 1
    assert len(result.cycles) == 2  # the holds are still split as the estimator splits them
    assert_same_curves(result, one_pressure_run(scenario))


@pytest.mark.parametrize("model", ["linear", "finite"])
def test_a_one_chamber_regimen_is_the_chamber_test_at_its_pressure(model):
    pressure = 60.0 * PA_PER_MMHG
    regimen = Regimen(
        (Chamber(GEOMETRY.loaded_half_length_m, pressure),),
        mode="uniform",
        inflation_s=5.0,
        hold_s=30.0,
        deflation_s=5.0,
        pause_s=20.0,
        session_s=3 * 60.0,
    )
    protocol = Protocol((Cycle(pressure, 5.0, 30.0, 20.0),) * 3, lead_s=0.0)
    common = dict(model=model, mesh="coarse", time_steps=STEPS)
    result = simulate(Scenario(GEOMETRY, regimen=regimen, **common))
    assert result.cycles == []  # a regimen's cycles are not chamber-test holds
    chamber_test = Scenario(GEOMETRY, protocol=protocol, **common)
    assert_same_curves(result, one_pressure_run(chamber_test, period_s=regimen.cycle_s))
