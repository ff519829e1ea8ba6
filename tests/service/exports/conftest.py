"""A patient's course for the report and FHIR tests: two visits, both legs measured."""

from __future__ import annotations

import dataclasses
import uuid
from datetime import UTC, datetime

import pytest

from app.patients.models import Patient
from tests.service.clinic import FAST_RECORDING, Clinic, recording_csv
from tests.service.records import new_patient, new_visit


@dataclasses.dataclass(frozen=True)
class MeasuredCourse:
    clinic: Clinic
    patient: Patient
    visit_ids: list[int]
    # (visit index, limb) -> recording id
    recordings: dict[tuple[int, str], int]


@pytest.fixture
def measured_course(sqlite_clinic: Clinic) -> MeasuredCourse:
    """Left leg affected, stiffening from 7 to 9 kPa between visits; right leg at 14 kPa."""
    clinic = sqlite_clinic
    author = clinic.accounts["clinician"].user
    url = clinic.settings.database_url
    patient = new_patient(
        url,
        author,
        name="Zoë Łukasiewicz",
        hospital_number=f"H{uuid.uuid4().hex[:8]}",
        diagnosis=f"lymphedema {uuid.uuid4().hex[:8]}",
    )
    visits = [
        new_visit(url, patient, author),
        new_visit(url, patient, author, visit_at=datetime(2026, 3, 16, 8, 15, tzinfo=UTC)),
    ]
    recordings, runs = {}, []
    for number, (visit, affected_mu) in enumerate(zip(visits, (7.0, 9.0), strict=True)):
        for limb, mu in (("left", affected_mu), ("right", 14.0)):
            data = recording_csv(dataclasses.replace(FAST_RECORDING, shear_modulus_kpa=mu))
            response = clinic.upload(
                data, visit_id=visit.id, limb=limb, affected=str(limb == "left").lower()
            )
            assert response.status_code == 202, response.text
            recordings[(number, limb)] = response.json()["recording_id"]
            runs.append(response.json()["analysis_run_id"])
    for run_id in runs:
        assert clinic.wait_for_run(run_id)["status"] == "succeeded"
    return MeasuredCourse(clinic, patient, [v.id for v in visits], recordings)
