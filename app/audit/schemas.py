"""The audit log as the API shows it."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from app.core.schemas import ReadSchema


class AuditEventRead(ReadSchema):
    id: int
    occurred_at: datetime
    actor_id: int | None
    action: str
    entity_type: str
    entity_id: str | None
    patient_id: int | None
    old: dict[str, Any] | None
    new: dict[str, Any] | None
    detail: str | None
    # A read's query parameters; identifying values were stored only redacted.
    query: dict[str, Any] | None = None
