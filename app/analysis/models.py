"""The analysis_run table: one row per estimation of a recording, never overwritten."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import (
    JSON,
    CheckConstraint,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
)
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow

# JSONB on PostgreSQL, so that exports and queries reach into results without re-parsing.
JsonDocument = JSON().with_variant(JSONB(), "postgresql")


class RunStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


def job_row_constraints() -> tuple[CheckConstraint, ...]:
    """The checks of a job row's status and progress (new objects for each table)."""
    return (
        CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed')", name="status_known"
        ),
        CheckConstraint("progress >= 0 AND progress <= 1", name="progress_fraction"),
    )


class JobRowColumns:
    """The columns of a job's row that its lifecycle (app/jobs/lifecycle.py) moves."""

    status: Mapped[str] = mapped_column(String(16), nullable=False, default=RunStatus.QUEUED)
    attempts: Mapped[int] = mapped_column(Integer, nullable=False, default=0)
    progress: Mapped[float] = mapped_column(Float, nullable=False, default=0.0)
    error: Mapped[str | None] = mapped_column(Text)
    requested_by_id: Mapped[int | None] = mapped_column(
        ForeignKey("user_account.id", ondelete="SET NULL")
    )
    created_at: Mapped[datetime] = mapped_column(nullable=False, default=utcnow)
    dispatched_at: Mapped[datetime | None]
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]


class AnalysisRun(JobRowColumns, Base):
    """An estimation of one recording with the parameters it used and what it found.

    ``result`` holds the estimator's full JSON (the shape of
    ``chamberlab analyze --json``); the headline columns repeat its numbers so
    that trends and exports can query them without parsing JSON.
    """

    __tablename__ = "analysis_run"
    __table_args__ = (
        *job_row_constraints(),
        Index("ix_analysis_run_recording_id_id", "recording_id", "id"),
        Index("ix_analysis_run_status", "status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    recording_id: Mapped[int] = mapped_column(
        ForeignKey("recording.id", ondelete="CASCADE"), nullable=False
    )
    estimator_version: Mapped[str | None] = mapped_column(String(32))
    parameters: Mapped[dict[str, Any]] = mapped_column(JsonDocument, nullable=False)
    result: Mapped[dict[str, Any] | None] = mapped_column(JsonDocument)

    mu_kpa: Mapped[float | None] = mapped_column(Float)
    mu_ci95_low_kpa: Mapped[float | None] = mapped_column(Float)
    mu_ci95_high_kpa: Mapped[float | None] = mapped_column(Float)
    k_m2: Mapped[float | None] = mapped_column(Float)
    k_ci95_low_m2: Mapped[float | None] = mapped_column(Float)
    k_ci95_high_m2: Mapped[float | None] = mapped_column(Float)
    k_status: Mapped[str | None] = mapped_column(String(32))
