"""The source paper's reference case, and the convergence that fixes the default mesh and step."""

from __future__ import annotations

import dataclasses

import pytest

from simulator.protocol import Protocol, TimeSteps
from simulator.simulation import simulate

PAPER_U_EU_MM = {50.0: 4.1, 80.0: 6.2, 100.0: 7.6}


@pytest.mark.slow
def test_undrained_drops_match_the_paper_and_every_hold_creeps(paper_result):
    cycles = paper_result.to_json()["cycles"]
    assert [c["pressure_mmhg"] for c in cycles] == pytest.approx(list(PAPER_U_EU_MM))
    for cycle in cycles:
        assert cycle["u_eu_mm"] == pytest.approx(PAPER_U_EU_MM[cycle["pressure_mmhg"]], rel=0.10)
        assert cycle["creep_detected"]
        assert cycle["u_ed_mm"] > 0


def _changes(coarse, refined) -> list[float]:
    pairs = [(a.u_eu_m, b.u_eu_m) for a, b in zip(coarse.cycles, refined.cycles, strict=True)]
    pairs += [(a.u_ed_m, b.u_ed_m) for a, b in zip(coarse.cycles, refined.cycles, strict=True)]
    return [abs(b / a - 1) for a, b in pairs]


@pytest.mark.slow
def test_refining_the_time_step_changes_the_split_by_less_than_one_percent(
    paper_scenario, paper_result
):
    refined = simulate(dataclasses.replace(paper_scenario, time_steps=TimeSteps(refinement=2)))
    assert refined.steps > 1.8 * paper_result.steps
    assert max(_changes(paper_result, refined)) < 0.01


@pytest.mark.slow
def test_refining_the_mesh_changes_the_split_by_less_than_one_percent(paper_scenario):
    """On the most nonlinear hold alone (100 mmHg), to keep the fine mesh affordable."""
    one_hold = dataclasses.replace(paper_scenario, protocol=Protocol.standard((100.0,)))
    default = simulate(one_hold)
    refined = simulate(dataclasses.replace(one_hold, mesh="fine"))
    assert refined.triangles == 4 * default.triangles
    assert max(_changes(default, refined)) < 0.01
