"""What the analysis-run API answers."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict

from app.analysis.models import RunStatus


class AnalysisRunSummary(BaseModel):
    """A run's state and headline numbers, without the full result."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    recording_id: int
    status: RunStatus
    attempts: int
    progress: float
    error: str | None
    estimator_version: str | None
    mu_kpa: float | None
    mu_ci95_low_kpa: float | None
    mu_ci95_high_kpa: float | None
    k_m2: float | None
    k_ci95_low_m2: float | None
    k_ci95_high_m2: float | None
    k_status: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class AnalysisRunRead(AnalysisRunSummary):
    """A run with its parameters and the estimator's full JSON result."""

    parameters: dict[str, Any]
    result: dict[str, Any] | None
