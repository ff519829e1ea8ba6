"""A stored simulation result, read through typed models: the simulator's JSON as the row
keeps it (the check against the model and, for a calibration, the calibration).

Every reader of a stored simulation goes through ``StoredSimulation``, never through
string keys. Results are stored forever and simulator versions add to them: the models
ignore keys they do not know, and a number the simulator could not give is stored as
null, so numbers are optional.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field

from app.analysis.result import Interval, Stored


class StoredSkin(Stored):
    youngs_modulus_mpa: float | None = None
    poisson_ratio: float | None = None
    thickness_mm: float | None = None


class ComparedHold(Stored):
    """One analysed hold: the undrained (u_eu) and drained (u_ed) inward displacement at the
    gauge, measured and simulated (mm)."""

    index: int
    pressure_mmhg: float
    measured_u_eu_mm: float | None = None
    measured_u_ed_mm: float | None = None
    simulated_u_eu_mm: float | None = None
    simulated_u_ed_mm: float | None = None


class Series(Stored):
    """Both curves at the same times (s on the recording's clock), decimated for drawing."""

    t_s: list[float]
    simulated_circumference_change_mm: list[float | None]
    measured_circumference_change_mm: list[float | None]


class StoredCheck(Stored):
    """The test re-simulated with the estimated (or calibrated) μ and k."""

    simulator_version: str | None = None
    model: str | None = None
    holds: list[ComparedHold] = Field(default_factory=list)
    rmse_mm: float | None = None
    rmse_percent_of_drop: float | None = None
    total_drop_mm: float | None = None
    series: Series | None = None
    warnings: list[str] = Field(default_factory=list)


class StoredPart(Stored):
    """One named part of a calibrated value's interval (``simulator.model_uncertainty``)."""

    name: str
    low: float
    high: float
    basis: str = ""


class StoredCalibration(Stored):
    """μ corrected for the skin and k at the patient's own M (METHOD.md section 6)."""

    mu_kpa: float | None = None
    mu_kpa_ci95: Interval | None = None
    mu_factor: float | None = None
    k_m2: float | None = None
    k_m2_ci95: Interval | None = None
    k_status: str | None = None
    k_reason: str | None = None
    m: float | None = None
    standard_m: float | None = None
    skin: StoredSkin | None = None
    skin_range_mpa: Interval | None = None
    skin_measured: bool | None = None
    readout: str | None = None
    model: str | None = None
    mu_parts_kpa: list[StoredPart] = Field(default_factory=list)
    k_parts_m2: list[StoredPart] = Field(default_factory=list)
    mu_dominant_text: str | None = None
    k_dominant_text: str | None = None
    converged: bool = False
    iterations: list[dict[str, Any]] = Field(default_factory=list)


class StoredSimulation(Stored):
    """The whole stored result of one simulation run."""

    simulator_version: str | None = None
    kind: str | None = None
    check: StoredCheck
    calibration: StoredCalibration | None = None

    @classmethod
    def read(cls, document: dict[str, Any] | None) -> StoredSimulation | None:
        """The stored result, or None for a row without one (queued, running, failed)."""
        return None if document is None else cls.model_validate(document)
