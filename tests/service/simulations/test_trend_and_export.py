"""The calibrated values reach the trend (a second view of each chart) and the cohort
export, from the latest succeeded calibration of each analysis run, on SQLite and
PostgreSQL; a run without a calibration has none."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import re

import pytest

from app.exports.columns import HEADER
from app.main import API_PREFIX
from app.simulations.job import simulate_run
from tests.service.clinic import Clinic, recording_csv
from tests.service.simulations.conftest import (
    CHEAP_CALIBRATION,
    CHEAP_CHECK,
    SHORT_RECORDING,
    SimulationClinic,
    analyse,
)

CALIBRATED_COLUMNS = {
    "simulation_run_id": "",
    "mu_calibrated_kpa": "kPa",
    "mu_calibrated_ci95_low_kpa": "kPa",
    "mu_calibrated_ci95_high_kpa": "kPa",
    "k_calibrated_m2": "m²",
    "k_calibrated_ci95_low_m2": "m²",
    "k_calibrated_ci95_high_m2": "m²",
    "m_calibrated": "",
    "rmse_mm": "mm",
    "simulator_version": "",
}
FIGURE = re.compile(r'<script type="application/json" id="fig-trend-(mu|k)">(.*?)</script>')


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


@pytest.fixture(params=["sqlite", "postgres"])
def calibrated(request, make_clinic) -> tuple[SimulationClinic, dict, int]:
    """Both legs analysed; the left one calibrated (then checked: a check is no calibration)."""
    clinic: Clinic = make_clinic(request.getfixturevalue(f"{request.param}_url"))
    left = SimulationClinic(clinic=clinic, analysis=analyse(clinic, SHORT_RECORDING))
    other_leg = recording_csv(dataclasses.replace(SHORT_RECORDING, seed=1))
    accepted = clinic.upload(other_leg, limb="right", affected="false")
    assert accepted.status_code == 202, accepted.text
    right = clinic.wait_for_run(accepted.json()["analysis_run_id"])
    assert right["status"] == "succeeded"
    calibration_id = left.new_simulation(CHEAP_CALIBRATION)
    assert simulate_run(calibration_id, left.context) == "succeeded"
    assert simulate_run(left.new_simulation(CHEAP_CHECK), left.context) == "succeeded"
    return left, right, calibration_id


def test_the_cohort_export_carries_the_latest_calibration(calibrated):
    left, right, calibration_id = calibrated
    clinic = left.clinic
    export = clinic.client.get(f"{API_PREFIX}/exports/cohort.csv", headers=clinic.headers("admin"))
    assert export.status_code == 200
    rows = {int(r["analysis_run_id"]): r for r in read_csv(export.text)}
    assert set(CALIBRATED_COLUMNS) <= set(HEADER)
    row = left.simulation(calibration_id)
    exported = rows[left.analysis["id"]]
    assert int(exported["simulation_run_id"]) == calibration_id
    assert float(exported["mu_calibrated_kpa"]) == row.mu_calibrated_kpa
    assert float(exported["mu_calibrated_ci95_low_kpa"]) == row.mu_calibrated_ci95_low_kpa
    assert float(exported["k_calibrated_m2"]) == row.k_calibrated_m2
    assert float(exported["k_calibrated_ci95_high_m2"]) == row.k_calibrated_ci95_high_m2
    assert float(exported["m_calibrated"]) == row.m_calibrated
    assert float(exported["rmse_mm"]) == row.rmse_mm
    assert exported["simulator_version"] == row.simulator_version
    assert float(exported["mu_kpa"]) == left.analysis["mu_kpa"]  # the standard value beside it
    uncalibrated = rows[right["id"]]
    assert all(uncalibrated[name] == "" for name in CALIBRATED_COLUMNS)

    dictionary = clinic.client.get(
        f"{API_PREFIX}/exports/data-dictionary.csv", headers=clinic.headers("admin")
    )
    entries = {e["column"]: e for e in read_csv(dictionary.text)}
    for name, unit in CALIBRATED_COLUMNS.items():
        assert entries[name]["unit"] == unit and entries[name]["description"], name


def test_the_trend_has_the_calibrated_values_and_a_switch(calibrated):
    left, _, calibration_id = calibrated
    clinic = left.clinic
    trend = clinic.client.get(
        f"{API_PREFIX}/patients/{clinic.patient.id}/trend", headers=clinic.headers()
    ).json()
    points = {p["limb"]: p for v in trend["visits"] for p in v["limbs"]}
    row = left.simulation(calibration_id)
    assert points["left"]["calibrated"]["simulation_run_id"] == calibration_id
    assert points["left"]["calibrated"]["mu_kpa"] == row.mu_calibrated_kpa
    assert points["left"]["calibrated"]["m"] == row.m_calibrated
    assert points["left"]["mu_kpa"] == left.analysis["mu_kpa"]
    assert points["right"]["calibrated"] is None

    page = clinic.client.get(f"/patients/{clinic.patient.id}", headers=clinic.headers())
    assert page.status_code == 200
    assert "Points whose analysis has not been calibrated are absent from that view" in page.text
    figures = {name: json.loads(body) for name, body in FIGURE.findall(page.text)}
    for name, value in (("mu", row.mu_calibrated_kpa), ("k", row.k_calibrated_m2)):
        figure = figures[name]
        (menu,) = figure["layout"]["updatemenus"]
        labels = [button["label"] for button in menu["buttons"]]
        assert labels == ["Reported values", "Calibrated values"]
        roles = [trace["meta"]["role"] for trace in figure["data"]]
        standard, calibrated_view = (button["args"][0]["visible"] for button in menu["buttons"])
        shown = [role for role, visible in zip(roles, calibrated_view, strict=True) if visible]
        # (with the band of the baseline's interval where the calibration has one)
        assert sorted(r for r in shown if r != "calibrated baseline band") == [
            "calibrated baseline",
            "calibrated measurement",
            "treatment",
        ]
        assert "calibrated measurement" not in [
            role for role, visible in zip(roles, standard, strict=True) if visible
        ]
        (trace,) = [t for t in figure["data"] if t["meta"]["role"] == "calibrated measurement"]
        assert trace["y"] == [value] and trace["visible"] is False  # the left leg only
