"""``/audit-events``: reading the audit log, for admins."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query

from app.audit.models import ACTIONS
from app.audit.schemas import AuditEventRead
from app.audit.service import AuditedQuery, audit_query, list_events, record_read
from app.audit_log.redaction import audit_event_out
from app.core.deps import SessionDep
from app.core.schemas import MAX_ID, Page, Text, Timestamp
from app.identity.deps import AdminUser

router = APIRouter(prefix="/audit-events", tags=["audit"])

Action = Literal[ACTIONS]  # type: ignore[valid-type]
OptionalId = Annotated[int | None, Query(ge=1, le=MAX_ID)]
# Ids, a listed action, the window's bounds and paging; the entity type is free text,
# stored only redacted.
READABLE_PARAMETERS = frozenset(
    {"user_id", "patient_id", "action", "since", "until", "limit", "offset"}
)


@router.get("", response_model=Page[AuditEventRead])
def list_audit_events(
    session: SessionDep,
    admin: AdminUser,
    user_id: OptionalId = None,
    patient_id: OptionalId = None,
    action: Action | None = None,
    entity_type: Annotated[Annotated[str, Text(40)] | None, Query()] = None,
    since: Annotated[Timestamp | None, Query(description="Events at or after")] = None,
    until: Annotated[Timestamp | None, Query(description="Events before")] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
) -> Page[AuditEventRead]:
    """Newest first. Identifying values are redacted unless the admin also has a clinical role."""
    query = audit_query(
        actor_id=user_id,
        patient_id=patient_id,
        action=action,
        entity_type=entity_type,
        since=since,
        until=until,
    )
    events, total = list_events(session=session, query=query, limit=limit, offset=offset)
    named = {"user_id": user_id, "patient_id": patient_id, "action": action,
             "entity_type": entity_type, "since": since, "until": until}  # fmt: skip
    asked = AuditedQuery({**named, "limit": limit, "offset": offset}, READABLE_PARAMETERS)
    record_read(
        session, actor=admin, entity_type="audit_log", route="GET /api/v1/audit-events", query=asked
    )
    session.commit()
    items = [audit_event_out(event, reader_is_clinical=admin.is_clinical) for event in events]
    return Page[AuditEventRead](items=items, total=total, limit=limit, offset=offset)
