"""What the analysis API accepts and answers: runs, a recording with its runs, and the
re-analysis request."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, create_model

from app.analysis.models import ReportedSource
from app.core.schemas import MAX_ID, Text
from app.jobs.models import RunStatus
from app.recordings.parameters import parameter_fields
from app.recordings.schemas import RecordingRead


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


class ReportedRead(BaseModel):
    """The values reported for a recording: its upload's analysis until a clinician chose
    another run or a calibration (``chosen_by`` then names them, with ``reason``)."""

    analysis_run_id: int
    simulation_run_id: int | None = Field(description="The calibration whose values are reported")
    source: ReportedSource
    mu_kpa: float | None
    k_m2: float | None
    chosen_by: str | None = Field(description="The clinician who chose; None for the upload's")
    chosen_at: datetime | None
    reason: str | None


class ReportedChoiceRequest(BaseModel):
    """Report another run of the recording, or a calibration of one (its calibrated μ and k)."""

    model_config = ConfigDict(extra="forbid")

    analysis_run_id: int = Field(ge=1, le=MAX_ID)
    simulation_run_id: int | None = Field(default=None, ge=1, le=MAX_ID)
    reason: Annotated[str, Text(2000)] = Field(description="Why these values are reported")


class RecordingWithRuns(RecordingRead):
    """A recording with every run of it, and the values reported for it."""

    runs: list[AnalysisRunSummary] = Field(description="Every run, newest first")
    reported: ReportedRead | None = Field(description="None while the recording has no run")


# New values for a re-analysis, one field per entry of the parameter list; anything left
# out keeps the value entered at upload.
ReanalyseRequest = create_model(
    "ReanalyseRequest",
    __config__=ConfigDict(extra="forbid"),
    __doc__="New values for a re-analysis; anything left out keeps the recording's value.",
    **parameter_fields(),
)
