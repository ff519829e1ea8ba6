"""Mass balance and the drained limit on the paper's section (coarse mesh, short protocol)."""

from __future__ import annotations

import numpy as np
import pytest

from simulator.constitutive import FiniteStrain, SmallStrain
from simulator.protocol import Protocol, TimeSteps
from simulator.spaces import build_spaces
from simulator.stepping import TimeStepper
from tests.simulator.sections import paper_section

PRESSURE_PA = 50 * 133.322


@pytest.fixture(scope="module")
def spaces():
    return build_spaces(paper_section("coarse"))


@pytest.mark.parametrize("formulation", [SmallStrain, FiniteStrain])
def test_volume_lost_equals_cumulative_outflow(spaces, formulation):
    protocol = Protocol.standard((50.0,), hold_s=60.0, pause_s=20.0)
    times = protocol.step_times(TimeSteps(max_s=10.0))
    history = TimeStepper(spaces, formulation).run(times, lambda t: float(protocol.pressure_pa(t)))
    volume_change = np.array(history.tissue_volume_change_m3)
    outflow = np.array(history.outflow_m3)
    assert outflow.max() > 0  # fluid left during the hold ...
    assert np.ptp(volume_change) > 0
    np.testing.assert_allclose(
        volume_change + outflow, 0.0, atol=1e-6 * np.abs(volume_change).max()
    )


@pytest.mark.parametrize("formulation", [SmallStrain, FiniteStrain])
def test_long_hold_reaches_the_static_drained_solution(spaces, formulation):
    """After ~10 consolidation times L² / c the pore pressure has gone and the displacement is
    the static drained one (one backward-Euler step of 10¹² s is that static problem)."""
    hold = 3.0e4
    times = np.concatenate([[0.0, 1.0], 1.0 + np.cumsum(np.geomspace(1.0, 4000.0, 40))])
    times = [*times[times < hold].tolist(), hold]
    history = TimeStepper(spaces, formulation).run(
        np.array(times), lambda t: PRESSURE_PA if t > 0 else 0.0, field_times_s=(hold,)
    )
    static = TimeStepper(spaces, formulation).run(
        np.array([0.0, 1e12]), lambda t: PRESSURE_PA, field_times_s=(1e12,)
    )
    x_long, x_static = history.fields[hold], static.fields[1e12]
    n_u = spaces.u_basis.N
    u_scale = np.abs(x_static[:n_u]).max()
    assert np.abs(x_long[:n_u] - x_static[:n_u]).max() < 1e-4 * u_scale
    assert np.abs(x_long[n_u:]).max() < 1e-4 * PRESSURE_PA
    assert np.abs(x_static[n_u:]).max() < 1e-6 * PRESSURE_PA
