"""Simulate, write the curve as a recording, analyse it with ``chamberlab analyze``."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from estimator.synthetic import write_csv
from estimator.tube import loaded_radius, shear_modulus_eq21

# The tube model neglects the skin: the paper finds μ₂₁ about 10 % above the simulation's μ
# (METHOD.md section 7). This model's undrained drops are ~5 % smaller than the paper's
# (3.9 against 4.1 mm at 50 mmHg), which adds about as much again.
OVERESTIMATE_LIMIT = 0.20


@pytest.mark.slow
def test_analyze_recovers_mu_within_the_skin_neglect_overestimate(paper_result, tmp_path, capsys):
    path = tmp_path / "simulated.csv"
    write_csv(paper_result.recording, path, decimals=5)
    assert main(["analyze", str(path), "--re-mm", "90", "--r0-mm", "60", "--json"]) == 0
    estimate = json.loads(capsys.readouterr().out)
    result = estimate["result"]
    assert len(estimate["cycles"]) == len(paper_result.cycles)
    true_mu_kpa = paper_result.scenario.tissue.shear_modulus_pa / 1e3
    assert 0 < result["mu_kpa"] / true_mu_kpa - 1 < OVERESTIMATE_LIMIT
    # ... and it is eq. 21 applied to the simulator's own split of that hold.
    cycle = paper_result.cycles[result["mu_cycle"]]
    g = paper_result.scenario.geometry
    r_e = loaded_radius(g.outer_radius_m, cycle.split.delta_c_undrained_m)
    mu_21 = shear_modulus_eq21(cycle.hold.pressure_pa, g.outer_radius_m, g.core_radius_m, r_e)
    assert result["mu_kpa"] == pytest.approx(mu_21 / 1e3, rel=0.01)
    assert result["k_status"] == "determined"
