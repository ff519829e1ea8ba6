"""Patients, visits and analysed recordings made directly, for tests that need one."""

from __future__ import annotations

import uuid
from datetime import UTC, datetime

from app.analysis.models import AnalysisRun
from app.core.db import session_factory, utcnow
from app.identity.models import User
from app.jobs.models import RunStatus
from app.patients.models import Patient
from app.patients.schemas import PatientCreate
from app.patients.service import create_patient
from app.recordings.models import Recording
from app.visits.models import Visit
from app.visits.schemas import VisitCreate
from app.visits.service import create_visit


def patient_fields(**overrides: object) -> dict[str, object]:
    """A valid patient as the API takes it (JSON), with ``overrides`` applied."""
    fields: dict[str, object] = {
        "name": "Erika Mustermann",
        "date_of_birth": "1961-05-17",
        "hospital_number": None,
        "sex": "female",
        "diagnosis": "secondary lymphedema",
        "stage": "II",
        "affected_side": "left",
        "notes": "referred after breast cancer surgery",
    }
    return {**fields, **overrides}


def new_patient(database_url: str, author: User, **fields: object) -> Patient:
    data = PatientCreate(**patient_fields(**fields))
    with session_factory(database_url)() as session:
        return create_patient(session=session, data=data, actor=author)


def new_visit(database_url: str, patient: Patient, author: User, **fields: object) -> Visit:
    values: dict[str, object] = {
        "visit_at": datetime(2026, 3, 2, 8, 15, tzinfo=UTC),
        "ipc_mode": "sequential",
        "ipc_chambers": 4,
        "ipc_pressures_mmhg": [60, 50, 40, 30],
        "notes": "swelling reduced",
    }
    values.update(fields)
    with session_factory(database_url)() as session:
        return create_visit(
            session=session, patient_id=patient.id, data=VisitCreate(**values), actor=author
        )


def add_analysed_recording(
    database_url: str,
    visit: Visit,
    *,
    limb: str,
    affected: bool,
    mu_kpa: float,
    k_m2: float | None,
    spread: float = 0.1,
    status: str = RunStatus.SUCCEEDED.value,
) -> Recording:
    """A recording with one run of ``status`` whose headline numbers are given (±spread)."""
    with session_factory(database_url)() as session:
        recording = Recording(
            visit_id=visit.id,
            limb=limb,
            affected=affected,
            original_filename=f"{limb}.csv",
            storage_key=str(uuid.uuid4()),
            sha256="0" * 64,
            size_bytes=0,
            samples=100,
            duration_s=600.0,
            sampling_hz=10.0,
            has_pressure=True,
            warnings=[],
            re_mm=90.0,
            r0_mm=60.0,
            b_mm=45.0,
            chamber_width_mm=90.0,
            test="two-chamber",
        )
        session.add(recording)
        session.flush()
        succeeded = status == RunStatus.SUCCEEDED.value
        session.add(
            AnalysisRun(
                recording_id=recording.id,
                status=status,
                attempts=1,
                progress=1.0 if succeeded else 0.0,
                parameters={},
                mu_kpa=mu_kpa if succeeded else None,
                mu_ci95_low_kpa=mu_kpa * (1 - spread) if succeeded else None,
                mu_ci95_high_kpa=mu_kpa * (1 + spread) if succeeded else None,
                k_m2=k_m2 if succeeded else None,
                k_ci95_low_m2=k_m2 / (1 + spread) if succeeded and k_m2 else None,
                k_ci95_high_m2=k_m2 * (1 + spread) if succeeded and k_m2 else None,
                k_status="ok" if succeeded and k_m2 else "no_creep",
                finished_at=utcnow(),
            )
        )
        session.commit()
        return recording
