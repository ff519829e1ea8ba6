"""The trend over visits and the pseudonymous cohort export, on the embedded SQLite mode."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import uuid
from datetime import UTC, datetime

import pytest
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.exports.columns import HEADER
from app.exports.sql import FORMULA_STARTS
from app.main import API_PREFIX
from app.patients.models import Patient
from tests.service.clinic import FAST_RECORDING, Clinic, recording_csv
from tests.service.records import new_patient, new_visit

INJECTION = '=HYPERLINK("http://evil.example","x")'


@dataclasses.dataclass(frozen=True)
class Course:
    clinic: Clinic
    patient: Patient
    visit_ids: list[int]
    run_ids: list[int]

    def export(self, **params: str) -> tuple[str, list[dict[str, str]]]:
        """cohort.csv for this course's diagnosis (other tests may share the database)."""
        response = self.clinic.client.get(
            f"{API_PREFIX}/exports/cohort.csv",
            params={"diagnosis": self.patient.diagnosis, **params},
            headers=self.clinic.headers("admin"),
        )
        assert response.status_code == 200, response.text
        return response.text, read_csv(response.text)


@pytest.fixture(params=["sqlite", "postgres"])
def clinic(request: pytest.FixtureRequest, make_clinic) -> Clinic:
    """The embedded mode on SQLite, and the same in-process runner on PostgreSQL."""
    if request.param == "sqlite":
        return make_clinic(request.getfixturevalue("sqlite_url"))
    return make_clinic(request.getfixturevalue("postgres_url"))


@pytest.fixture
def course(clinic: Clinic) -> Course:
    """Two visits 14 days apart, both legs measured at each; the affected leg stiffens."""
    author = clinic.accounts["clinician"].user
    url = clinic.settings.database_url
    patient = new_patient(url, author, diagnosis=f"lymphedema {uuid.uuid4().hex[:8]}")
    first = new_visit(url, patient, author)
    second = new_visit(
        url, patient, author, visit_at=datetime(2026, 3, 16, 8, 15, tzinfo=UTC),
        bandaging=INJECTION,
    )  # fmt: skip
    run_ids = []
    for visit_id, affected_mu in ((first.id, 7.0), (second.id, 9.0)):
        for limb, mu in (("left", affected_mu), ("right", 14.0)):
            data = recording_csv(dataclasses.replace(FAST_RECORDING, shear_modulus_kpa=mu))
            response = clinic.upload(
                data, visit_id=visit_id, limb=limb, affected=str(limb == "left").lower()
            )
            assert response.status_code == 202, response.text
            run_ids.append(response.json()["analysis_run_id"])
    for run_id in run_ids:
        assert clinic.wait_for_run(run_id)["status"] == "succeeded"
    return Course(clinic, patient, [first.id, second.id], run_ids)


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_trend_gives_change_from_baseline_and_limb_ratio(course: Course):
    clinic = course.clinic
    response = clinic.client.get(
        f"{API_PREFIX}/patients/{course.patient.id}/trend", headers=clinic.headers("therapist")
    )
    assert response.status_code == 200, response.text
    trend = response.json()
    assert trend["baseline_visit_id"] == course.visit_ids[0]
    assert [v["visit_id"] for v in trend["visits"]] == course.visit_ids
    assert [v["days_since_baseline"] for v in trend["visits"]] == [0.0, 14.0]
    runs = {run_id: clinic.run(run_id) for run_id in course.run_ids}

    for visit in trend["visits"]:
        limbs = {point["limb"]: point for point in visit["limbs"]}
        assert set(limbs) == {"left", "right"}
        left, right = limbs["left"], limbs["right"]
        assert left["mu_kpa"] == runs[left["analysis_run_id"]]["mu_kpa"]
        ratio = visit["affected_to_unaffected"]
        assert math.isclose(ratio["mu_ratio"], left["mu_kpa"] / right["mu_kpa"])

    base, later = ({p["limb"]: p for p in v["limbs"]}["left"] for v in trend["visits"])
    assert base["mu_change_kpa"] == 0.0
    assert math.isclose(later["mu_change_kpa"], later["mu_kpa"] - base["mu_kpa"])
    assert later["mu_change_kpa"] > 1.0  # made 7 → 9 kPa
    assert trend["visits"][1]["treatment"]["bandaging"] == INJECTION


def test_cohort_export_is_pseudonymous_safe_and_latest_per_recording(course: Course):
    clinic = course.clinic
    text, rows = course.export()

    assert list(rows[0]) == list(HEADER)
    assert sorted(int(r["analysis_run_id"]) for r in rows) == sorted(course.run_ids)
    assert {r["study_code"] for r in rows} == {course.patient.study_code}
    assert sorted({float(r["days_since_baseline"]) for r in rows}) == [0.0, 14.0]
    assert {r["affected"] for r in rows if r["limb"] == "left"} == {"true"}
    assert course.patient.name not in text
    assert "1961-05-17" not in text
    for run_id in course.run_ids:
        run = clinic.run(run_id)
        row = next(r for r in rows if int(r["analysis_run_id"]) == run_id)
        assert float(row["mu_kpa"]) == run["mu_kpa"]
        assert float(row["cycle1_mu_kpa"]) == run["result"]["cycles"][0]["mu_kpa"]
        assert int(row["n_cycles"]) == len(run["result"]["cycles"])
        assert row["cycle1_flags"] == " | ".join(run["result"]["cycles"][0]["flags"])
        assert [float(p) for p in row["ipc_pressures_mmhg"].split(";")] == [60, 50, 40, 30]

    # The formula typed into a free-text field arrives as inert text.
    assert {r["bandaging"] for r in rows} - {""} == {"'" + INJECTION}
    for record in rows:
        for value in record.values():
            if value.startswith(FORMULA_STARTS):
                float(value)  # only numbers may start with '-' or '+'

    with session_factory(clinic.settings.database_url)() as session:
        exports = session.scalars(
            select(AuditEvent).where(
                AuditEvent.action == "export", AuditEvent.detail.contains(course.patient.diagnosis)
            )
        ).all()
    assert [e.actor_id for e in exports] == [clinic.accounts["admin"].user.id]


def test_cohort_export_filters_and_history(course: Course):
    clinic = course.clinic
    author = clinic.accounts["clinician"].user
    other = new_patient(
        clinic.settings.database_url, author, diagnosis=course.patient.diagnosis, stage="I"
    )
    visit = new_visit(clinic.settings.database_url, other, author)
    accepted = clinic.upload(recording_csv(), visit_id=visit.id).json()
    clinic.wait_for_run(accepted["analysis_run_id"])
    reanalysed = clinic.client.post(
        f"{API_PREFIX}/recordings/{accepted['recording_id']}/reanalyse",
        json={"b_mm": 40},
        headers=clinic.headers(),
    ).json()
    clinic.wait_for_run(reanalysed["id"])

    _, reported = course.export(stage="I")  # a re-analysis is reported only when chosen
    assert [int(r["analysis_run_id"]) for r in reported] == [accepted["analysis_run_id"]]
    chosen = clinic.client.put(
        f"{API_PREFIX}/recordings/{accepted['recording_id']}/reported",
        json={"analysis_run_id": reanalysed["id"], "reason": "b measured at 40 mm"},
        headers=clinic.headers(),
    )
    assert chosen.status_code == 200, chosen.text
    _, latest = course.export(stage="I")
    assert [int(r["analysis_run_id"]) for r in latest] == [reanalysed["id"]]
    assert float(latest[0]["b_mm"]) == 40.0
    _, history = course.export(stage="I", all_runs="true")
    assert sorted(int(r["analysis_run_id"]) for r in history) == sorted(
        [accepted["analysis_run_id"], reanalysed["id"]]
    )
    _, stage_two = course.export(stage="II")
    assert sorted(int(r["analysis_run_id"]) for r in stage_two) == sorted(course.run_ids)
    _, late = course.export(visit_from="2026-03-10", visit_to="2026-03-31")
    assert {float(r["days_since_baseline"]) for r in late} == {14.0}
    assert len(late) == 2


def test_data_dictionary_describes_every_column(sqlite_clinic: Clinic):
    response = sqlite_clinic.client.get(
        f"{API_PREFIX}/exports/data-dictionary.csv", headers=sqlite_clinic.headers("admin")
    )
    assert response.status_code == 200
    entries = read_csv(response.text)
    assert [e["column"] for e in entries] == list(HEADER)
    assert all(e["description"] for e in entries)
    assert {e["unit"] for e in entries if e["column"].endswith("_kpa")} == {"kPa"}
