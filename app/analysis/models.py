"""The analysis_run table: one row per estimation of a recording, never overwritten; and
the reported_choice table: which values are reported for a recording, and why."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import CheckConstraint, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, JsonDocument, utcnow
from app.jobs.models import JobRowColumns, job_row_constraints


class AnalysisRun(JobRowColumns, Base):
    """An estimation of one recording with the parameters it used and what it found.

    ``result`` holds the estimator's full JSON (the shape of ``chamberlab analyze
    --json``, read through ``result.py``); the headline columns repeat its numbers so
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


class ReportedSource(StrEnum):
    STANDARD = "standard"  # the analysis run's own μ and k
    CALIBRATED = "calibrated"  # the μ and k of a calibration of that run against the model


class ReportedChoice(Base):
    """A clinician's choice of the values reported for a recording, with the reason.

    Rows are only added: the newest row of a recording is its reported value, the older
    ones are the history of the choice. A recording without a row reports its upload's
    analysis (its first run). A calibrated choice keeps the calibrated numbers it chose,
    so that everything below the simulations reads the reported value from this table.
    """

    __tablename__ = "reported_choice"
    __table_args__ = (
        CheckConstraint("source IN ('standard', 'calibrated')", name="source_known"),
        CheckConstraint(
            "(source = 'calibrated') = (simulation_run_id IS NOT NULL)",
            name="calibrated_names_its_simulation",
        ),
        Index("ix_reported_choice_recording_id_id", "recording_id", "id"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    recording_id: Mapped[int] = mapped_column(
        ForeignKey("recording.id", ondelete="CASCADE"), nullable=False
    )
    analysis_run_id: Mapped[int] = mapped_column(
        ForeignKey("analysis_run.id", ondelete="CASCADE"), nullable=False
    )
    simulation_run_id: Mapped[int | None] = mapped_column(
        ForeignKey("simulation_run.id", ondelete="CASCADE")
    )
    source: Mapped[str] = mapped_column(String(16), nullable=False)
    reason: Mapped[str] = mapped_column(Text, nullable=False)
    chosen_by_id: Mapped[int | None] = mapped_column(
        ForeignKey("user_account.id", ondelete="SET NULL")
    )
    chosen_at: Mapped[datetime] = mapped_column(nullable=False, default=utcnow)
    # The calibrated values chosen (empty for a standard choice: those are the run's).
    mu_kpa: Mapped[float | None] = mapped_column(Float)
    mu_ci95_low_kpa: Mapped[float | None] = mapped_column(Float)
    mu_ci95_high_kpa: Mapped[float | None] = mapped_column(Float)
    k_m2: Mapped[float | None] = mapped_column(Float)
    k_ci95_low_m2: Mapped[float | None] = mapped_column(Float)
    k_ci95_high_m2: Mapped[float | None] = mapped_column(Float)
    k_status: Mapped[str | None] = mapped_column(String(32))
