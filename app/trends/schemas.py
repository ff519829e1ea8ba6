"""The shape of a patient's trend."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, Field

from app.analysis.headline import Headline, RunHeadline
from app.recordings.models import Limb
from app.visits.schemas import Treatment


class CalibratedPoint(Headline):
    """The latest succeeded calibration of a limb point's analysis run: μ corrected for the
    skin, k at the patient's own M (METHOD.md section 6)."""

    simulation_run_id: int
    m: float | None


class LimbPoint(RunHeadline):
    """One limb at one visit: the reported values of its latest recording (standard or
    calibrated, as ``source`` says), and that run's latest calibration (None when it has
    none)."""

    limb: Limb
    affected: bool
    recording_id: int
    analysis_run_id: int
    source: Literal["standard", "calibrated"] = Field(
        description="Whether the reported μ and k are the run's own or a calibration's"
    )
    mu_change_kpa: float | None
    mu_change_pct: float | None
    k_change_m2: float | None
    k_change_pct: float | None
    calibrated: CalibratedPoint | None = None


class LimbRatio(BaseModel):
    """Affected over unaffected limb at one visit (None where either value is missing)."""

    mu_ratio: float | None
    mu_ratio_ci95: tuple[float, float] | None = Field(
        default=None, description="95 % interval, from the two legs' intervals"
    )
    k_ratio: float | None
    k_ratio_ci95: tuple[float, float] | None = None


class TrendVisit(BaseModel):
    visit_id: int
    visit_at: datetime
    visit_utc_offset_min: int = Field(description="UTC offset of the local time of day")
    days_since_baseline: float
    treatment: Treatment
    limbs: list[LimbPoint]
    affected_to_unaffected: LimbRatio | None


class TrendRead(BaseModel):
    """Per visit and limb, μ and k, their change from the limb's baseline, and the treatment.

    The patient's baseline is their first visit, from which
    ``days_since_baseline`` counts; changes compare each limb with its own
    earliest measured visit.
    """

    patient_id: int
    study_code: str
    baseline_visit_id: int | None
    visits: list[TrendVisit]
