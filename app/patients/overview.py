"""What the patient page shows, read in one transaction with its audit rows committed once.

The page shows the patient, the visit timeline, each visit's recordings and the
trend. Each has an API of its own that audits and commits by itself; here the
same reads share one transaction (and the trend reuses the timeline's visits),
and the four audit rows the separate reads would write land together.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.patients.models import Patient
from app.patients.service import TRAIL, get_patient
from app.trends.schemas import TrendRead
from app.trends.service import audit_trend_view, trend_of
from app.users.models import User
from app.visits.models import Visit
from app.visits.service import (
    RecordingState,
    audit_recording_list,
    audit_visit_list,
    recording_states,
    visits_of,
)


@dataclass(frozen=True)
class PatientOverview:
    patient: Patient
    visits: list[Visit]  # the first ``visit_limit`` of them, in time order
    visit_total: int
    recordings: list[RecordingState]  # clinical roles only
    trend: TrendRead | None  # clinical roles only


def patient_overview(
    *, session: Session, patient_id: int, user: User, visit_limit: int
) -> PatientOverview:
    """The patient page's records; every part of it audited as its own API audits it."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    everything, total = visits_of(session=session, patient_id=patient.id)
    visits = everything[:visit_limit]
    TRAIL.viewed(session, user, patient)
    audit_visit_list(session=session, user=user, patient_id=patient.id, shown=len(visits))
    recordings: list[RecordingState] = []
    trend = None
    if user.is_clinical:
        visit_ids = [visit.id for visit in visits]
        recordings = recording_states(
            session=session, patient_id=patient.id, visit_ids=visit_ids, user=user
        )
        audit_recording_list(
            session=session,
            user=user,
            patient_id=patient.id,
            shown=len(recordings),
            visits=len(visit_ids),
        )
        trend = trend_of(session=session, patient=patient, visits=everything)
        audit_trend_view(session=session, user=user, patient_id=patient.id)
    session.commit()
    return PatientOverview(
        patient=patient, visits=visits, visit_total=total, recordings=recordings, trend=trend
    )
