"""Visits and their treatment records: create, read, list, change and delete, each audited."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.analysis.headline import HEADLINE_COLUMNS, headline_fields
from app.analysis.models import AnalysisRun, RunStatus
from app.audit.service import record_event
from app.audit.trail import Trail
from app.auth.deps import get_readable
from app.core.db import count_rows
from app.core.errors import PermissionDeniedError, UnprocessableError
from app.core.schemas import refuse_clearing
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.recordings.removal import delete_with_raw_files
from app.recordings.storage import RawFileStore
from app.users.models import User
from app.visits.models import Visit
from app.visits.schemas import VisitCreate, VisitUpdate, check_pressure_count

AUDITED_FIELDS = (
    "ipc_mode",
    "ipc_chambers",
    "ipc_pressures_mmhg",
    "ipc_inflation_s",
    "ipc_hold_s",
    "ipc_deflation_s",
    "ipc_session_min",
    "ipc_sessions_per_day",
    "bandaging",
    "stockings",
    "notes",
)


def visit_snapshot(visit: Visit) -> dict[str, Any]:
    return {
        "visit_at": visit.visit_at_local,
        **{field: getattr(visit, field) for field in AUDITED_FIELDS},
    }


TRAIL = Trail("visit", snapshot=visit_snapshot, patient_of=lambda visit: visit.patient_id)


def create_visit(*, session: Session, patient_id: int, data: VisitCreate, actor: User) -> Visit:
    patient = get_patient(session=session, patient_id=patient_id, user=actor)
    visit = Visit(
        patient_id=patient.id, created_by_id=actor.id, **data.model_dump(exclude={"visit_at"})
    )
    visit.set_visit_at(data.visit_at)
    return TRAIL.insert(session, actor, visit)


def get_visit(*, session: Session, visit_id: int, user: User) -> Visit:
    """The visit, or NotFoundError; checks that ``user`` may see patient records at all."""
    return get_readable(session, Visit, visit_id, "visit", user)


def view_visit(*, session: Session, visit_id: int, user: User) -> Visit:
    return TRAIL.view(session, user, get_visit(session=session, visit_id=visit_id, user=user))


def visits_of(
    *,
    session: Session,
    patient_id: int,
    since: datetime | None = None,
    until: datetime | None = None,
    limit: int | None = None,
    offset: int = 0,
) -> tuple[list[Visit], int]:
    """The patient's visits in time order, optionally within [since, until), and how many
    match; not audited (the caller audits what it shows)."""
    query = select(Visit).where(Visit.patient_id == patient_id)
    if since is not None:
        query = query.where(Visit.visit_at >= since)
    if until is not None:
        query = query.where(Visit.visit_at < until)
    ordered = query.order_by(Visit.visit_at, Visit.id).offset(offset)
    visits = list(session.scalars(ordered if limit is None else ordered.limit(limit)))
    if limit is None and offset == 0:
        return visits, len(visits)  # all of them: no need to count
    return visits, count_rows(session, query)


def audit_visit_list(*, session: Session, user: User, patient_id: int, shown: int) -> None:
    TRAIL.listed(session, user, patient_id=patient_id, detail=f"list of {shown} visits")


def list_visits(
    *,
    session: Session,
    patient_id: int,
    user: User,
    since: datetime | None = None,
    until: datetime | None = None,
    limit: int,
    offset: int,
) -> tuple[list[Visit], int]:
    """The patient's visits in time order, optionally within [since, until); one audit row."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    visits, total = visits_of(
        session=session, patient_id=patient.id, since=since, until=until, limit=limit, offset=offset
    )
    audit_visit_list(session=session, user=user, patient_id=patient.id, shown=len(visits))
    session.commit()
    return visits, total


def _assign(visit: Visit, field: str, value: Any) -> None:
    # The time of day is kept with the zone offset it was recorded in.
    if field == "visit_at":
        visit.set_visit_at(value)
    else:
        setattr(visit, field, value)


def update_visit(*, session: Session, visit_id: int, data: VisitUpdate, actor: User) -> Visit:
    visit = get_visit(session=session, visit_id=visit_id, user=actor)
    fields = data.model_dump(exclude_unset=True)
    refuse_clearing(fields, ("visit_at",))
    try:
        check_pressure_count(
            fields.get("ipc_chambers", visit.ipc_chambers),
            fields.get("ipc_pressures_mmhg", visit.ipc_pressures_mmhg),
        )
    except ValueError as error:
        raise UnprocessableError(str(error)) from None
    TRAIL.apply(session, actor, visit, fields, assign=_assign)
    session.commit()
    return visit


def delete_visit(*, session: Session, store: RawFileStore, visit_id: int, actor: User) -> None:
    """Delete the visit with its recordings and their raw files; the audit log keeps the record."""
    visit = get_visit(session=session, visit_id=visit_id, user=actor)
    delete_with_raw_files(
        session=session,
        store=store,
        actor=actor,
        trail=TRAIL,
        record=visit,
        recordings=Recording.visit_id == visit.id,
    )


@dataclass(frozen=True)
class RecordingState:
    """A recording of a visit, the state of its newest run and its newest succeeded result."""

    recording_id: int
    visit_id: int
    limb: str
    affected: bool
    original_filename: str
    uploaded_at: datetime
    run_status: str | None
    run_progress: float | None
    result_run_id: int | None
    mu_kpa: float | None
    mu_ci95_kpa: tuple[float, float] | None
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_status: str | None


# Built once: an alias makes a proxy of each of the table's columns, and per call that cost
# more than the query.
LATEST_RUN = AnalysisRun.__table__.alias("latest_run")
RESULT_RUN = AnalysisRun.__table__.alias("result_run")


def _newest_run_id(*conditions: Any):
    """Per recording row of the enclosing query, its newest run's id (of those matching)."""
    return (
        select(func.max(AnalysisRun.id))
        .where(AnalysisRun.recording_id == Recording.id, *conditions)
        .correlate(Recording)
        .scalar_subquery()
    )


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
            *(result.c[column.key] for column in HEADLINE_COLUMNS),
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .outerjoin(latest, latest.c.id == _newest_run_id())
        .outerjoin(
            result,
            result.c.id == _newest_run_id(AnalysisRun.status == RunStatus.SUCCEEDED.value),
        )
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
            **headline_fields(row),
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
