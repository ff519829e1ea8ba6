"""Hiding identifying values in audit rows from readers without a clinical role."""

from __future__ import annotations

from typing import Any

from app.audit.models import AuditEvent
from app.audit.schemas import AuditEventRead
from app.patients.models import IDENTIFYING_FIELDS as PATIENT_IDENTIFYING_FIELDS

REDACTED = "[redacted]"

# Which audited values identify a person, per entity type.
IDENTIFYING_FIELDS: dict[str, frozenset[str]] = {
    "patient": frozenset(PATIENT_IDENTIFYING_FIELDS),
    # A visit's exact moment, with the study code, points to the person seen that day.
    "visit": frozenset({"notes", "visit_at"}),
    # A file's original name may carry the patient's name.
    "recording": frozenset({"original_filename"}),
}


def _redact(values: dict[str, Any] | None, hidden: frozenset[str]) -> dict[str, Any] | None:
    if values is None:
        return None
    return {key: REDACTED if key in hidden else value for key, value in values.items()}


def audit_event_out(event: AuditEvent, *, reader_is_clinical: bool) -> AuditEventRead:
    out = AuditEventRead.model_validate(event)
    hidden = IDENTIFYING_FIELDS.get(event.entity_type, frozenset())
    if reader_is_clinical or not hidden:
        return out
    return out.model_copy(update={"old": _redact(out.old, hidden), "new": _redact(out.new, hidden)})
