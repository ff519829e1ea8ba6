"""An audit event. Rows are only ever inserted; the database refuses updates, deletes and
truncation, and each row carries the link of a hash chain (app/audit/chain.py)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, CheckConstraint, ForeignKey, Index, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow

ACTIONS = (
    "view",
    "create",
    "update",
    "delete",
    "export",
    "login",
    "logout",
    "login_failed",
    "download",
    "refused",
)
ACTION_VALUES = ", ".join(f"'{action}'" for action in ACTIONS)


class AuditEvent(Base):
    __tablename__ = "audit_event"
    __table_args__ = (
        CheckConstraint(f"action IN ({ACTION_VALUES})", name="action"),
        Index("ix_audit_event_patient_id_occurred_at", "patient_id", "occurred_at"),
        Index("ix_audit_event_actor_id_occurred_at", "actor_id", "occurred_at"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    occurred_at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    actor_id: Mapped[int | None] = mapped_column(ForeignKey("user_account.id"))
    action: Mapped[str] = mapped_column(String(20))
    entity_type: Mapped[str] = mapped_column(String(40))
    entity_id: Mapped[str | None] = mapped_column(String(64))
    # Deliberately not a foreign key: the history of a deleted patient must survive it.
    patient_id: Mapped[int | None]
    old: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    new: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    detail: Mapped[str | None] = mapped_column(Text)
    # The query parameters of a read, as stored: identifying values only as a redaction
    # marker (app/audit/service.py: AuditedQuery). None where the read took none.
    query: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # HMAC-SHA256 (hex) of the previous row's digest and this row's content. Empty only on
    # rows written before the chain began.
    prev_digest: Mapped[str | None] = mapped_column(String(64))
    digest: Mapped[str | None] = mapped_column(String(64))
