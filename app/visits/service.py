"""Visits and their treatment records: create, read, list, change and delete, each audited."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.audit.trail import Trail
from app.auth.deps import get_readable
from app.core.db import count_rows
from app.core.errors import UnprocessableError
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
    query = select(Visit).where(Visit.patient_id == patient.id)
    if since is not None:
        query = query.where(Visit.visit_at >= since)
    if until is not None:
        query = query.where(Visit.visit_at < until)
    total = count_rows(session, query)
    visits = list(session.scalars(query.order_by(Visit.visit_at).limit(limit).offset(offset)))
    TRAIL.listed(session, user, patient_id=patient.id, detail=f"list of {len(visits)} visits")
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
