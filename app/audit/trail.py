"""The audit trail of one kind of record: what to snapshot, and one row per access or change."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, TypeVar

from sqlalchemy.orm import Session

from app.audit.models import AuditEvent
from app.audit.service import Actor, AuditedQuery, changes, record_event, record_list_view

RecordT = TypeVar("RecordT")


@dataclass(frozen=True)
class Trail:
    """How records of ``entity_type`` are audited.

    ``snapshot`` gives the audited field values of a record; ``patient_of`` the
    patient it belongs to (None for records that are not patient data).
    """

    entity_type: str
    snapshot: Callable[[Any], dict[str, Any]]
    patient_of: Callable[[Any], int | None]

    def _record(
        self, session: Session, actor: Actor | None, action: str, record: Any, **values: Any
    ) -> AuditEvent:
        return record_event(
            session,
            actor=actor,
            action=action,
            entity_type=self.entity_type,
            entity_id=record.id,
            patient_id=self.patient_of(record),
            **values,
        )

    def created(self, session: Session, actor: Actor | None, record: Any) -> AuditEvent:
        """Call after a flush, so that the record has its id."""
        return self._record(session, actor, "create", record, new=self.snapshot(record))

    def insert(self, session: Session, actor: Actor | None, record: RecordT) -> RecordT:
        """Add ``record``, audit its creation and commit both together."""
        session.add(record)
        session.flush()
        self.created(session, actor, record)
        session.commit()
        return record

    def viewed(
        self, session: Session, actor: Actor, record: Any, *, detail: str | None = None
    ) -> AuditEvent:
        return self._record(session, actor, "view", record, detail=detail)

    def viewed_all(
        self,
        session: Session,
        actor: Actor,
        records: Iterable[Any],
        *,
        query: AuditedQuery | None = None,
    ) -> AuditEvent:
        """One "view" row for the rows of a list, naming the patient of each, with the
        list's query parameters."""
        shown = [self.patient_of(record) for record in records]
        return record_list_view(
            session,
            actor=actor,
            entity_type=self.entity_type,
            patient_ids=[patient_id for patient_id in shown if patient_id is not None],
            query=query,
        )

    def view(self, session: Session, actor: Actor, record: RecordT) -> RecordT:
        """``record``, once its view is audited and committed."""
        self.viewed(session, actor, record)
        session.commit()
        return record

    def listed(
        self,
        session: Session,
        actor: Actor,
        *,
        patient_id: int,
        detail: str,
        query: AuditedQuery | None = None,
    ) -> AuditEvent:
        """One row for a list of a patient's records of this type, with its query parameters."""
        return record_event(
            session,
            actor=actor,
            action="view",
            entity_type=self.entity_type,
            entity_id=None,
            patient_id=patient_id,
            detail=detail,
            query=query,
        )

    def changed(
        self,
        session: Session,
        actor: Actor,
        record: Any,
        before: dict[str, Any],
        after: dict[str, Any] | None = None,
    ) -> AuditEvent | None:
        """One row with the old and new value of each changed field; none if nothing changed.

        ``after`` defaults to the record's snapshot now.
        """
        old, new = changes(before, self.snapshot(record) if after is None else after)
        if not new:
            return None
        return self._record(session, actor, "update", record, old=old, new=new)

    def apply(
        self,
        session: Session,
        actor: Actor,
        record: Any,
        fields: dict[str, Any],
        assign: Callable[[Any, str, Any], None] = setattr,
    ) -> AuditEvent | None:
        """Set ``fields`` on ``record`` (through ``assign``) and audit what that changed."""
        before = self.snapshot(record)
        for name, value in fields.items():
            assign(record, name, value)
        return self.changed(session, actor, record, before)

    def deleted(self, session: Session, actor: Actor, record: Any) -> AuditEvent:
        """Call before the delete: the row keeps what was removed."""
        return self._record(session, actor, "delete", record, old=self.snapshot(record))
