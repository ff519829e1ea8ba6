"""The report of one recording for the patient record: what it shows, gathered in one place.

The numbers are those of the run reported for the recording (``app/analysis/reported``),
with the limb's baseline comparison, the other leg at the same visit and the limb's
course over the visits, all from the patient's trend. Printing is audited.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import Integer, literal, select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.analysis.reported import reported_run_id
from app.analysis.result import StoredAnalysis
from app.audit.service import record_event
from app.core.db import utcnow
from app.core.errors import UnprocessableError
from app.identity.models import User
from app.patients.models import Patient
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.recordings.service import get_recording
from app.trends.schemas import LimbPoint, LimbRatio, TrendVisit
from app.trends.service import trend_of
from app.visits.models import Visit
from app.visits.service import visits_of


@dataclass(frozen=True)
class CoursePoint:
    """The limb at one visit, for the report's small trend."""

    visit_at: datetime
    utc_offset_min: int
    point: LimbPoint
    this_visit: bool


@dataclass(frozen=True)
class RecordingReport:
    clinic_name: str
    patient: Patient
    identified: bool  # name, hospital number and date of birth shown (clinical roles only)
    visit: Visit
    recording: Recording
    run: AnalysisRun
    stored: StoredAnalysis
    limb: LimbPoint | None
    other_leg: LimbPoint | None
    ratio: LimbRatio | None
    course: list[CoursePoint]
    printed_at: datetime
    printed_by: str

    @property
    def findings(self) -> list[str]:
        """The estimator's findings in its own words: the recording's, then each hold's."""
        lines = list(self.stored.warnings)
        for cycle in self.stored.cycles:
            lines += [
                f"Hold {cycle.index + 1} ({cycle.pressure_mmhg:.0f} mmHg): {flag}"
                for flag in cycle.flags
            ]
        return lines


def reported_run(session: Session, recording_id: int) -> AnalysisRun:
    reported = reported_run_id(literal(recording_id, Integer()))
    run = session.scalar(select(AnalysisRun).where(AnalysisRun.id == reported))
    if run is None or run.result is None:
        raise UnprocessableError(
            f"recording {recording_id} has no finished analysis yet: there is nothing to report"
        )
    return run


def _visit_of(visits: list[TrendVisit], visit_id: int) -> TrendVisit | None:
    return next((visit for visit in visits if visit.visit_id == visit_id), None)


def gather_report(
    *, session: Session, recording_id: int, user: User, clinic_name: str, printed: bool = True
) -> RecordingReport:
    """Everything the report shows; the print is audited (committed before it is sent),
    unless ``printed`` is False: the caller sends it on otherwise, and audits that."""
    recording, visit = get_recording(session=session, recording_id=recording_id, user=user)
    run = reported_run(session, recording.id)
    stored = StoredAnalysis.read(run.result)
    assert stored is not None  # reported_run has a result
    patient = get_patient(session=session, patient_id=visit.patient_id, user=user)
    visits, _ = visits_of(session=session, patient_id=patient.id)
    trend = trend_of(session=session, patient=patient, visits=visits)
    shown = _visit_of(trend.visits, visit.id)
    points = shown.limbs if shown else []
    limb = next((p for p in points if p.recording_id == recording.id), None)
    other = next((p for p in points if p.limb != recording.limb), None)
    course = [
        CoursePoint(v.visit_at, v.visit_utc_offset_min, p, v.visit_id == visit.id)
        for v in trend.visits
        for p in v.limbs
        if p.limb == recording.limb
    ]
    if printed:
        audit_print(session, user, recording.id, patient.id, run.id)
    return RecordingReport(
        clinic_name=clinic_name,
        patient=patient,
        identified=user.is_clinical,
        visit=visit,
        recording=recording,
        run=run,
        stored=stored,
        limb=limb,
        other_leg=other,
        ratio=shown.affected_to_unaffected if shown else None,
        course=course,
        printed_at=utcnow(),
        printed_by=user.name,
    )


def audit_print(
    session: Session, user: User, recording_id: int, patient_id: int, run_id: int
) -> None:
    record_event(
        session,
        actor=user,
        action="export",  # a print leaves the system as an export does
        entity_type="report",
        entity_id=recording_id,
        patient_id=patient_id,
        detail=f"printed: recording report PDF of analysis run {run_id}",
    )
    session.commit()
