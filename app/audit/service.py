"""Writing audit events, and selecting them for the audit log."""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import date, datetime
from decimal import Decimal
from enum import Enum
from typing import Any, Protocol

from sqlalchemy import ColumnElement, Select, and_, insert, or_, select
from sqlalchemy.orm import Session

from app.audit.chain import seal_rows
from app.audit.models import AuditEvent
from app.core.db import count_rows, utcnow


class Actor(Protocol):
    """Who acted: a signed-in user (the audit trail needs only its id)."""

    @property
    def id(self) -> int: ...


def json_value(value: Any) -> Any:
    """A JSON-safe form of a column value (dates as ISO 8601, enums as their value)."""
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, datetime | date):
        return value.isoformat()
    if isinstance(value, Decimal):
        return float(value)
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): json_value(v) for k, v in value.items()}
    return value


# Parameters that page through a read rather than narrow it.
PAGING_PARAMETERS = frozenset({"limit", "offset", "page"})


def redaction_marker(value: Any) -> str:
    """What the audit trail keeps of an identifying value: its length, never its text."""
    return f"[redacted: {len(str(value))} characters]"


@dataclass(frozen=True)
class AuditedQuery:
    """The query parameters of a read, as its audit row stores them.

    Only the parameters named ``readable`` (sort, page, a choice from a fixed list) are
    kept as given; every other one, a search term above all, is stored only as
    ``redaction_marker``: audit rows can never be changed or removed, so a name written
    into one would outlive the patient's removal and could not be taken back. Parameters
    not given (None) are left out.
    """

    values: Mapping[str, Any]
    readable: Collection[str] = field(default_factory=frozenset)

    def filters(self) -> list[str]:
        """The names of the parameters given that narrow the read (not its paging)."""
        return [
            name
            for name, value in self.values.items()
            if value is not None and name not in PAGING_PARAMETERS
        ]

    def stored(self) -> dict[str, Any] | None:
        """The row's ``query``: readable values as JSON, the others redacted; None if empty."""
        kept = {
            name: json_value(value) if name in self.readable else redaction_marker(value)
            for name, value in self.values.items()
            if value is not None
        }
        return kept or None


def record_event(
    session: Session,
    *,
    actor: Actor | None,
    action: str,
    entity_type: str,
    entity_id: int | str | None,
    patient_id: int | None = None,
    old: dict[str, Any] | None = None,
    new: dict[str, Any] | None = None,
    detail: str | None = None,
    query: AuditedQuery | None = None,
) -> AuditEvent:
    """Add an audit row to the caller's transaction, so that it lands with the change."""
    event = AuditEvent(
        actor_id=actor.id if actor is not None else None,
        action=action,
        entity_type=entity_type,
        entity_id=None if entity_id is None else str(entity_id),
        patient_id=patient_id,
        old=json_value(old) if old is not None else None,
        new=json_value(new) if new is not None else None,
        detail=detail,
        query=query.stored() if query is not None else None,
    )
    session.add(event)
    return event


def record_read(
    session: Session,
    *,
    actor: Actor | None,
    entity_type: str,
    route: str,
    patient_id: int | None = None,
    action: str = "view",
    query: AuditedQuery | None = None,
) -> AuditEvent:
    """One row for a read of a list that is not patient records (the audit log, the users)
    or for a refused request: the route and the names of the filters used (``query``'s
    parameters given, paging aside) in its detail; their values only in ``query``,
    redacted where they may identify."""
    used = sorted(query.filters()) if query is not None else []
    detail = route + (f" filtered by {', '.join(used)}" if used else "")
    return record_event(
        session,
        actor=actor,
        action=action,
        entity_type=entity_type,
        entity_id=None,
        patient_id=patient_id,
        detail=detail,
        query=query,
    )


def record_views(
    session: Session,
    *,
    actor: Actor,
    entity_type: str,
    shown: Iterable[tuple[int, int | None]],
    detail: str | None = None,
) -> None:
    """One "view" row per (entity id, patient id) shown, in one statement of the caller's
    transaction: a list page's fifty rows through the unit of work cost more than the page."""
    occurred_at = utcnow()
    rows = [
        {
            "occurred_at": occurred_at,
            "actor_id": actor.id,
            "action": "view",
            "entity_type": entity_type,
            "entity_id": str(entity_id),
            "patient_id": patient_id,
            "detail": detail,
        }
        for entity_id, patient_id in shown
    ]
    if rows:
        session.flush()  # pending rows join the chain first, so that these link after them
        seal_rows(session.connection(), rows)
        session.execute(insert(AuditEvent), rows)


# Marks each patient id in a list view's detail, so that a filter by patient finds the view.
SHOWN_ID_MARK = "#"


def list_view_detail(label: str, entity_type: str, patient_ids: Sequence[int]) -> str:
    """The detail of one list view's row, naming every patient shown, e.g.
    "list of 2 patients shown: #12 #15"."""
    named = " ".join(f"{SHOWN_ID_MARK}{patient_id}" for patient_id in patient_ids)
    return f"{label} of {len(patient_ids)} {entity_type}s shown: {named}".rstrip()


def record_list_view(
    session: Session,
    *,
    actor: Actor,
    entity_type: str,
    patient_ids: Sequence[int],
    label: str = "list",
    query: AuditedQuery | None = None,
) -> AuditEvent:
    """One "view" row for a list of several patients' records, naming them all in its
    detail: a row per patient shown cost a quarter of the list page."""
    return record_event(
        session,
        actor=actor,
        action="view",
        entity_type=entity_type,
        entity_id=None,
        detail=list_view_detail(label, entity_type, patient_ids),
        query=query,
    )


def concerns_patient(patient_id: int) -> ColumnElement[bool]:
    """The rows about one patient: those that carry its id, and the list views naming it."""
    named = (AuditEvent.detail + " ").like(f"%{SHOWN_ID_MARK}{patient_id} %")
    return or_(
        AuditEvent.patient_id == patient_id,
        and_(AuditEvent.patient_id.is_(None), AuditEvent.action == "view", named),
    )


def changes(
    before: Mapping[str, Any], after: Mapping[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The old and new values of the fields that differ between two snapshots."""
    changed = [key for key in after if json_value(before.get(key)) != json_value(after[key])]
    return {k: before.get(k) for k in changed}, {k: after[k] for k in changed}


def audit_query(
    *,
    actor_id: int | None = None,
    patient_id: int | None = None,
    action: str | None = None,
    entity_type: str | None = None,
    since: datetime | None = None,
    until: datetime | None = None,
) -> Select[AuditEvent]:
    query = select(AuditEvent)
    if actor_id is not None:
        query = query.where(AuditEvent.actor_id == actor_id)
    if patient_id is not None:
        query = query.where(concerns_patient(patient_id))
    if action is not None:
        query = query.where(AuditEvent.action == action)
    if entity_type is not None:
        query = query.where(AuditEvent.entity_type == entity_type)
    if since is not None:
        query = query.where(AuditEvent.occurred_at >= since)
    if until is not None:
        query = query.where(AuditEvent.occurred_at < until)
    return query


def list_events(
    *, session: Session, query: Select[AuditEvent], limit: int, offset: int
) -> tuple[list[AuditEvent], int]:
    """One page of the events ``query`` selects, newest first, and how many it selects."""
    newest_first = query.order_by(AuditEvent.occurred_at.desc(), AuditEvent.id.desc())
    events = list(session.scalars(newest_first.limit(limit).offset(offset)))
    return events, count_rows(session, query)
