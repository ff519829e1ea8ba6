"""The recordings of some visits with the state of their analysis: the newest run's status
and progress, and the reported run's headline (the visit page, the patient page)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.headline import RunHeadline, headline_values
from app.analysis.models import AnalysisRun
from app.analysis.reported import (
    REPORTED_CHOICE,
    current_choice,
    latest_run_id,
    reported_headline_columns,
    reported_run_id,
    reported_source,
)
from app.audit.service import record_event
from app.core.errors import PermissionDeniedError
from app.identity.models import User
from app.recordings.models import Recording
from app.visits.models import Visit


class RecordingState(RunHeadline):
    """A recording of a visit, the state of its newest run and its reported result."""

    recording_id: int
    visit_id: int
    limb: str
    affected: bool
    original_filename: str
    uploaded_at: datetime
    run_status: str | None
    run_progress: float | None
    result_run_id: int | None
    reported_source: str | None


# Built once: an alias makes a proxy of each of the table's columns, and per call that cost
# more than the query.
LATEST_RUN = AnalysisRun.__table__.alias("latest_run")
RESULT_RUN = AnalysisRun.__table__.alias("result_run")


def recording_states(
    *, session: Session, patient_id: int, visit_ids: Sequence[int], user: User
) -> list[RecordingState]:
    """The recordings of some of the patient's visits, in upload order, with their analysis
    state, in one query; not audited (see ``audit_recording_list``). For clinicians and
    therapists, as the recordings API."""
    if not user.is_clinical:
        raise PermissionDeniedError("recordings are shown to clinicians and therapists only")
    if not visit_ids:
        return []
    latest, result = LATEST_RUN, RESULT_RUN
    rows = session.execute(
        select(
            Recording.id,
            Recording.visit_id,
            Recording.limb,
            Recording.affected,
            Recording.original_filename,
            Recording.uploaded_at,
            latest.c.status,
            latest.c.progress,
            result.c.id.label("result_run_id"),
            *reported_headline_columns(result),
            reported_source(),
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .outerjoin(latest, latest.c.id == latest_run_id(Recording.id))
        .outerjoin(result, result.c.id == reported_run_id(Recording.id))
        .outerjoin(REPORTED_CHOICE, current_choice(Recording.id))
        .where(Visit.patient_id == patient_id, Recording.visit_id.in_(list(visit_ids)))
        .order_by(Recording.id)
    ).all()
    return [
        RecordingState(
            recording_id=row.id,
            visit_id=row.visit_id,
            limb=row.limb,
            affected=row.affected,
            original_filename=row.original_filename,
            uploaded_at=row.uploaded_at,
            run_status=row.status,
            run_progress=row.progress,
            result_run_id=row.result_run_id,
            reported_source=row.reported_source if row.result_run_id is not None else None,
            **headline_values(row),
        )
        for row in rows
    ]


def audit_recording_list(
    *, session: Session, user: User, patient_id: int, shown: int, visits: int
) -> None:
    """One row for the recordings of ``visits`` visits; none when no visit was asked about."""
    if not visits:
        return
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="recording",
        entity_id=None,
        patient_id=patient_id,
        detail=f"list of {shown} recordings of {visits} visits",
    )


def recordings_of_visits(
    *, session: Session, patient_id: int, visit_ids: Sequence[int], user: User
) -> list[RecordingState]:
    """``recording_states``, with one audit row; commits."""
    states = recording_states(
        session=session, patient_id=patient_id, visit_ids=visit_ids, user=user
    )
    audit_recording_list(
        session=session, user=user, patient_id=patient_id, shown=len(states), visits=len(visit_ids)
    )
    session.commit()
    return states
