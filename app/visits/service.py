"""Visits and their treatment records: create, read, list and change, each audited (deleting
one, with its recordings' raw files, is ``app/removal``'s)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.audit.service import AuditedQuery
from app.audit.trail import Trail
from app.core.db import count_rows
from app.core.errors import UnprocessableError
from app.core.schemas import refuse_clearing
from app.identity.deps import get_readable
from app.identity.models import User
from app.patients.service import get_patient
from app.visits.models import Visit
from app.visits.schemas import VISIT_FIELDS, VisitCreate, VisitUpdate, check_pressure_count


def visit_snapshot(visit: Visit) -> dict[str, Any]:
    return {
        "visit_at": visit.visit_at_local,
        **{field: getattr(visit, field) for field in VISIT_FIELDS},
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


# A visit's moment identifies the patient seen then: the bounds are stored only redacted.
READABLE_LIST_PARAMETERS = frozenset({"limit", "offset"})


def audit_visit_list(
    *, session: Session, user: User, patient_id: int, shown: int, query: AuditedQuery | None = None
) -> None:
    TRAIL.listed(
        session, user, patient_id=patient_id, detail=f"list of {shown} visits", query=query
    )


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
    query = AuditedQuery(
        {"since": since, "until": until, "limit": limit, "offset": offset},
        READABLE_LIST_PARAMETERS,
    )
    audit_visit_list(
        session=session, user=user, patient_id=patient.id, shown=len(visits), query=query
    )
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
