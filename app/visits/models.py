"""A visit, with the IPC, bandaging and stocking treatment in effect since the previous one."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

from sqlalchemy import JSON, ForeignKey, Index, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow


class Visit(Base):
    __tablename__ = "visit"
    __table_args__ = (Index("ix_visit_patient_id_visit_at", "patient_id", "visit_at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patient.id", ondelete="CASCADE"))
    # The local time of day matters (limb size varies through the day), so the
    # UTC offset it was recorded in is kept beside the UTC instant.
    visit_at: Mapped[datetime]
    visit_utc_offset_min: Mapped[int]
    ipc_mode: Mapped[str | None] = mapped_column(String(40))
    ipc_chambers: Mapped[int | None]
    ipc_pressures_mmhg: Mapped[list[float] | None] = mapped_column(JSON)
    ipc_inflation_s: Mapped[float | None]
    ipc_hold_s: Mapped[float | None]
    ipc_deflation_s: Mapped[float | None]
    ipc_session_min: Mapped[float | None]
    ipc_sessions_per_day: Mapped[int | None]
    bandaging: Mapped[str | None] = mapped_column(String(200))
    stockings: Mapped[str | None] = mapped_column(String(200))
    notes: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("user_account.id"))

    @property
    def visit_at_local(self) -> datetime:
        """The visit time in the zone offset it was recorded in."""
        offset = timezone(timedelta(minutes=self.visit_utc_offset_min))
        return self.visit_at.astimezone(offset)

    def set_visit_at(self, value: datetime) -> None:
        offset = value.utcoffset()
        if offset is None:
            raise ValueError("visit_at must carry a time zone")
        self.visit_at = value
        self.visit_utc_offset_min = round(offset.total_seconds() / 60)
