"""What the planning API accepts and answers: a compression pump's physical range, checked
field by field (a 422 names the field and its range)."""

from __future__ import annotations

from itertools import pairwise
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.jobs.models import RunStatus

MAX_REGIMENS = 3
Seconds = Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)]


class ChamberIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    width_mm: Annotated[float, Field(gt=0, le=300, allow_inf_nan=False)]
    pressure_mmhg: Annotated[float, Field(gt=0, le=200, allow_inf_nan=False)]


class RegimenIn(BaseModel):
    """One regimen: chambers distal to proximal, one mode, its times."""

    model_config = ConfigDict(extra="forbid")

    name: Annotated[str, Field(min_length=1, max_length=60)]
    mode: Literal["sequential", "gradient", "uniform"]
    chambers: Annotated[list[ChamberIn], Field(min_length=1, max_length=12)]
    inflation_s: Seconds
    hold_s: Seconds
    deflation_s: Seconds
    pause_s: Seconds
    session_min: Annotated[float, Field(gt=0, le=240, allow_inf_nan=False)]

    @model_validator(mode="after")
    def _pressures_fit_the_mode(self) -> RegimenIn:
        pressures = [c.pressure_mmhg for c in self.chambers]
        if self.mode == "uniform" and len(set(pressures)) > 1:
            raise ValueError("chambers: a uniform regimen has one pressure in every chamber")
        if self.mode == "gradient" and any(b > a for a, b in pairwise(pressures)):
            raise ValueError(
                "chambers: a gradient regimen's pressures must not rise from the distal to "
                "the proximal chamber"
            )
        return self


class PlanCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    leg: Literal["left", "right"]
    tissue: Literal["reported", "standard", "calibrated"] = "reported"
    regimens: Annotated[list[RegimenIn], Field(min_length=1, max_length=MAX_REGIMENS)]
    # The model and mesh the predictions run on (the finite-strain model by default).
    model: Literal["finite", "linear"] = "finite"
    mesh: Literal["coarse", "default"] = "default"


class TissueRead(BaseModel):
    mu_kpa: float
    k_m2: float
    k_range_m2: tuple[float, float]
    source: Literal["standard", "calibrated"]
    analysis_run_id: int


class RegimenResult(BaseModel):
    name: str
    volume_ml_per_session: float
    volume_ml_per_session_range: tuple[float, float]
    volume_ml_per_cycle: list[float]
    cycles_simulated: int
    cycles_in_session: int
    peak_pore_pressure_kpa: float
    drainage_time_constant_s: float
    wall_s: float


class PlanRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    patient_id: int
    leg: str
    status: RunStatus
    progress: float
    error: str | None
    model_version: str
    inputs: dict[str, Any]
    tissue: TissueRead
    results: list[RegimenResult] | None = None

    @model_validator(mode="before")
    @classmethod
    def _results_from_row(cls, data: Any) -> Any:
        result = getattr(data, "result", None)
        if result is not None and not isinstance(data, dict):
            fields = {name: getattr(data, name) for name in cls.model_fields if name != "results"}
            return {**fields, "results": result.get("regimens")}
        return data
