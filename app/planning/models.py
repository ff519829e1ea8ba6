"""The treatment_plan table: one row per plan of compression regimens for one leg.

A row is never overwritten: a new request makes a new row. ``inputs`` holds the request,
``tissue`` the tissue values the plan rests on (and whether standard or calibrated),
``result`` the predictions once the plan job has run.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import CheckConstraint, ForeignKey, Index, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, JsonDocument
from app.jobs.models import JobRowColumns, job_row_constraints


class TreatmentPlan(JobRowColumns, Base):
    __tablename__ = "treatment_plan"
    __table_args__ = (
        *job_row_constraints(),
        CheckConstraint("leg IN ('left', 'right')", name="leg_known"),
        Index("ix_treatment_plan_patient_id_id", "patient_id", "id"),
        Index("ix_treatment_plan_status", "status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(
        ForeignKey("patient.id", ondelete="CASCADE"), nullable=False
    )
    leg: Mapped[str] = mapped_column(String(8), nullable=False)
    inputs: Mapped[dict[str, Any]] = mapped_column(JsonDocument, nullable=False)
    tissue: Mapped[dict[str, Any]] = mapped_column(JsonDocument, nullable=False)
    result: Mapped[dict[str, Any] | None] = mapped_column(JsonDocument)
    model_version: Mapped[str] = mapped_column(String(32), nullable=False)
