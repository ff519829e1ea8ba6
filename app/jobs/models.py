"""What every job's row holds: its status, attempts, progress, error, moments and lease.

Each kind of job keeps its rows in a table of its own (``analysis_run``,
``simulation_run``), built from ``JobRowColumns`` with ``job_row_constraints``;
``lifecycle.py`` moves those columns.
"""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import TYPE_CHECKING, Any

from sqlalchemy import CheckConstraint, Float, ForeignKey, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow


class RunStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


FINISHED = frozenset({RunStatus.SUCCEEDED.value, RunStatus.FAILED.value})


def job_row_constraints() -> tuple[CheckConstraint, ...]:
    """The checks of a job row's status and progress (new objects for each table)."""
    return (
        CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed')", name="status_known"
        ),
        CheckConstraint("progress >= 0 AND progress <= 1", name="progress_fraction"),
    )


class JobRowColumns:
    """The columns of a job's row that its lifecycle moves."""

    if TYPE_CHECKING:
        # Each table declares its own primary key; the lifecycle only names it.
        id: Mapped[int]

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
    # Renewed by the running attempt's heartbeat; once past, the attempt counts as lost.
    lease_expires_at: Mapped[datetime | None]


def polled_state(row: JobRowColumns) -> dict[str, Any]:
    """What a progress bar polls of a job's row: its state only, no clinical numbers (so
    that polling writes no audit rows; the pages it leads to are audited)."""
    return {
        "status": row.status,
        "progress": row.progress,
        "error": row.error,
        "finished": row.status in FINISHED,
    }
