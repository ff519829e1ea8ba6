"""Each recording reports one run: its upload's analysis until a clinician chooses a
re-analysis or a calibration, with a reason; the choice is audited, can be changed back,
and the patient list, the trend, the recording API and the cohort export follow it."""

from __future__ import annotations

import csv
import dataclasses
import io

import pytest
from pypdf import PdfReader
from sqlalchemy import select

from app.analysis.models import AnalysisRun
from app.analysis.service import create_run
from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.exports import report_pdf
from app.main import API_PREFIX
from app.planning.service import tissue_values
from app.recordings.models import Recording
from app.recordings.parameters import AnalysisParameters
from app.simulations.job import simulate_run
from tests.service.clinic import Clinic
from tests.service.simulations.conftest import (
    CHEAP_CALIBRATION,
    CHEAP_CHECK,
    SHORT_RECORDING,
    SimulationClinic,
    analyse,
)


def reanalysed(clinic: Clinic, recording_id: int, **changes: object) -> dict:
    answer = clinic.client.post(
        f"{API_PREFIX}/recordings/{recording_id}/reanalyse", json=changes, headers=clinic.headers()
    )
    assert answer.status_code == 202, answer.text
    run = clinic.wait_for_run(answer.json()["id"])
    assert run["status"] == "succeeded", run["error"]
    return run


def recording(clinic: Clinic, recording_id: int, role: str = "clinician") -> dict:
    answer = clinic.client.get(
        f"{API_PREFIX}/recordings/{recording_id}", headers=clinic.headers(role)
    )
    assert answer.status_code == 200, answer.text
    return answer.json()


def choose(clinic: Clinic, recording_id: int, role: str = "clinician", **body: object):
    return clinic.client.put(
        f"{API_PREFIX}/recordings/{recording_id}/reported", json=body, headers=clinic.headers(role)
    )


def trend_point(clinic: Clinic) -> dict:
    trend = clinic.client.get(
        f"{API_PREFIX}/patients/{clinic.patient.id}/trend", headers=clinic.headers()
    ).json()
    (point,) = [p for v in trend["visits"] for p in v["limbs"]]
    return point


def exported(clinic: Clinic, recording_id: int, query: str = "") -> list[dict[str, str]]:
    """The cohort export's rows of one recording (the PostgreSQL database is shared)."""
    answer = clinic.client.get(
        f"{API_PREFIX}/exports/cohort.csv{query}", headers=clinic.headers("admin")
    )
    assert answer.status_code == 200, answer.text
    rows = csv.DictReader(io.StringIO(answer.text))
    return [row for row in rows if int(row["recording_id"]) == recording_id]


def choice_audits(clinic: Clinic) -> list[AuditEvent]:
    with session_factory(clinic.settings.database_url)() as session:
        rows = list(
            session.scalars(
                select(AuditEvent)
                .where(
                    AuditEvent.entity_type == "reported_value",
                    AuditEvent.patient_id == clinic.patient.id,
                )
                .order_by(AuditEvent.id)
            )
        )
        session.expunge_all()
        return rows


@pytest.fixture(params=["sqlite", "postgres"])
def clinic(request, make_clinic) -> Clinic:
    return make_clinic(request.getfixturevalue(f"{request.param}_url"))


def test_a_reanalysis_is_reported_only_when_a_clinician_chooses_it(clinic):
    upload = analyse(clinic, SHORT_RECORDING)
    recording_id = upload["recording_id"]
    what_if = reanalysed(clinic, recording_id, m=0.2)
    assert what_if["k_m2"] != upload["k_m2"]

    reported = recording(clinic, recording_id)["reported"]
    assert reported["analysis_run_id"] == upload["id"] and reported["source"] == "standard"
    assert reported["k_m2"] == upload["k_m2"] and reported["chosen_by"] is None
    point = trend_point(clinic)
    assert point["analysis_run_id"] == upload["id"] and point["k_m2"] == upload["k_m2"]
    assert point["source"] == "standard"
    (row,) = exported(clinic, recording_id)
    assert int(row["analysis_run_id"]) == upload["id"] and row["reported"] == "standard"

    chosen = choose(clinic, recording_id, analysis_run_id=what_if["id"], reason="M measured: 0.2")
    assert chosen.status_code == 200, chosen.text
    reported = recording(clinic, recording_id)["reported"]
    assert reported["analysis_run_id"] == what_if["id"] and reported["k_m2"] == what_if["k_m2"]
    assert reported["reason"] == "M measured: 0.2" and reported["chosen_by"]
    assert reported["chosen_at"] is not None
    assert trend_point(clinic)["k_m2"] == what_if["k_m2"]
    (row,) = exported(clinic, recording_id)
    assert int(row["analysis_run_id"]) == what_if["id"]
    all_runs = {
        int(r["analysis_run_id"]): r["reported"]
        for r in exported(clinic, recording_id, "?all_runs=true")
    }
    assert all_runs == {upload["id"]: "", what_if["id"]: "standard"}

    back = choose(clinic, recording_id, analysis_run_id=upload["id"], reason="M back to default")
    assert back.status_code == 200, back.text
    assert recording(clinic, recording_id)["reported"]["analysis_run_id"] == upload["id"]
    assert trend_point(clinic)["k_m2"] == upload["k_m2"]
    audits = choice_audits(clinic)
    assert [a.detail for a in audits] == ["M measured: 0.2", "M back to default"]
    assert [a.new["analysis_run_id"] for a in audits] == [what_if["id"], upload["id"]]
    assert all(a.entity_id == str(recording_id) and a.patient_id for a in audits)


def planned_tissue(clinic: Clinic, run_id: int) -> dict:
    with session_factory(clinic.settings.database_url)() as session:
        return tissue_values(session, session.get(AnalysisRun, run_id), "reported")


def test_a_calibration_reported_is_the_trends_and_the_exports_and_the_plans_value(clinic):
    upload = analyse(clinic, SHORT_RECORDING)
    left = SimulationClinic(clinic=clinic, analysis=upload)
    calibration_id = left.new_simulation(CHEAP_CALIBRATION)
    assert simulate_run(calibration_id, left.context) == "succeeded"
    calibration = left.simulation(calibration_id)
    assert trend_point(clinic)["mu_kpa"] == upload["mu_kpa"]  # calibrated, not yet reported
    assert planned_tissue(clinic, upload["id"])["source"] == "standard"

    chosen = choose(
        clinic,
        upload["recording_id"],
        analysis_run_id=upload["id"],
        simulation_run_id=calibration_id,
        reason="skin correction wanted",
    )
    assert chosen.status_code == 200, chosen.text
    body = chosen.json()
    assert body["source"] == "calibrated" and body["simulation_run_id"] == calibration_id
    assert body["mu_kpa"] == calibration.mu_calibrated_kpa
    point = trend_point(clinic)
    assert point["source"] == "calibrated" and point["mu_kpa"] == calibration.mu_calibrated_kpa
    assert point["k_m2"] == calibration.k_calibrated_m2
    (row,) = exported(clinic, upload["recording_id"])
    assert row["reported"] == "calibrated" and int(row["simulation_run_id"]) == calibration_id
    assert float(row["mu_kpa"]) == upload["mu_kpa"]  # the standard column stays beside it
    assert float(row["mu_calibrated_kpa"]) == calibration.mu_calibrated_kpa
    redcap = clinic.client.get(f"{API_PREFIX}/exports/redcap.csv", headers=clinic.headers("admin"))
    (event,) = [
        r
        for r in csv.DictReader(io.StringIO(redcap.text))
        if r["record_id"] == clinic.patient.study_code
    ]
    assert float(event["left_mu_kpa"]) == pytest.approx(calibration.mu_calibrated_kpa)
    tissue = planned_tissue(clinic, upload["id"])  # a plan rests on what is reported
    pdf = clinic.client.get(
        f"{API_PREFIX}/recordings/{upload['recording_id']}/report.pdf", headers=clinic.headers()
    )
    text = " ".join(
        " ".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf.content)).pages).split()
    )
    assert "this model's calibration, chosen as the reported value" in text
    assert report_pdf.kpa(calibration.mu_calibrated_kpa) in text
    assert tissue["source"] == "calibrated" and tissue["k_m2"] == calibration.k_calibrated_m2
    visit_page = clinic.client.get(f"/visits/{clinic.visit.id}", headers=clinic.headers())
    assert visit_page.status_code == 200


def test_a_choice_is_refused_for_another_recordings_run_or_an_unfinished_one(clinic):
    first = analyse(clinic, SHORT_RECORDING)
    other = analyse(clinic, dataclasses.replace(SHORT_RECORDING, seed=1))
    recording_id = first["recording_id"]
    refused = choose(clinic, recording_id, analysis_run_id=other["id"], reason="wrong one")
    assert refused.status_code == 422 and "not a run of recording" in refused.json()["detail"]
    with session_factory(clinic.settings.database_url)() as session:
        stored = session.get(Recording, recording_id)
        queued = create_run(
            session=session,
            recording=stored,
            parameters=AnalysisParameters.model_validate(first["parameters"]),
            actor=None,
        )
        session.commit()
        queued_id = queued.id
    refused = choose(clinic, recording_id, analysis_run_id=queued_id, reason="not done")
    assert refused.status_code == 422 and "queued" in refused.json()["detail"]
    with session_factory(clinic.settings.database_url)() as session:
        failed = session.get(AnalysisRun, queued_id)
        failed.status = "failed"
        session.commit()
    refused = choose(clinic, recording_id, analysis_run_id=queued_id, reason="failed")
    assert refused.status_code == 422 and "failed" in refused.json()["detail"]
    left = SimulationClinic(clinic=clinic, analysis=first)
    check_id = left.new_simulation(CHEAP_CHECK)
    assert simulate_run(check_id, left.context) == "succeeded"
    refused = choose(
        clinic, recording_id, analysis_run_id=first["id"], simulation_run_id=check_id, reason="x"
    )
    assert refused.status_code == 422 and "not a calibration" in refused.json()["detail"]
    blank = choose(clinic, recording_id, analysis_run_id=first["id"], reason="   ")
    assert blank.status_code == 422
    therapist = choose(
        clinic, recording_id, role="therapist", analysis_run_id=first["id"], reason="mine"
    )
    assert therapist.status_code == 403
    assert choice_audits(clinic) == []
    assert (
        recording(clinic, recording_id, "therapist")["reported"]["analysis_run_id"] == first["id"]
    )
