"""The paper's simulation (METHOD.md section 6), run once for the slow tests that share it."""

from __future__ import annotations

import pytest

from estimator.geometry import Geometry
from simulator.simulation import Scenario, simulate

PAPER_GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)


@pytest.fixture(scope="session")
def paper_scenario() -> Scenario:
    return Scenario(PAPER_GEOMETRY)


@pytest.fixture(scope="session")
def paper_result(paper_scenario):
    return simulate(paper_scenario)
