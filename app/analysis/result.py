"""A stored analysis result, read through typed models: the estimator's JSON as the run
keeps it (``chamberlab analyze --json``).

Every reader of a stored result goes through ``StoredAnalysis``, never through string
keys, so that a renamed key fails in a test rather than on a page. Results are stored
forever and estimator versions add to them: the models ignore keys they do not know,
and what not every version wrote is optional. The cohort export reads the same keys in
SQL; it names them through ``key``, which refuses a name the model does not have.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

Interval = tuple[float, float]


class Stored(BaseModel):
    """A part of a stored document: unknown keys are ignored, the values never changed."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    @classmethod
    def key(cls, name: str) -> str:
        """``name``, once it is known to be a key of this part (for a path in SQL)."""
        if name not in cls.model_fields:
            raise KeyError(f"{cls.__name__} has no key {name!r}")
        return name


class StoredRecording(Stored):
    """What the reader found in the file (``Recording.summary``)."""

    samples: int | None = None
    duration_s: float | None = None
    sampling_hz: float | None = None
    warnings: list[str] = []


class StoredGeometry(Stored):
    """The radii the estimator used, whichever inputs gave them."""

    re_mm: float
    r0_mm: float
    b_mm: float | None = None
    chamber_width_mm: float | None = None
    test: str | None = None


class StoredFinding(Stored):
    """One finding of the estimator: a stable code, its severity, one sentence and the
    numbers it quotes (estimator 0.2; earlier results carry the sentences only)."""

    code: str
    severity: str | None = None
    message: str = ""
    cycle: int | None = None
    time_s: float | None = None
    size_mm: float | None = None
    rate_mm_per_min: float | None = None
    value: float | None = None


class StoredPart(Stored):
    """One named part of an interval: the range that source of uncertainty alone gives."""

    part: str
    label: str | None = None
    low: float
    high: float


class StoredExcluded(Stored):
    """A hold that gives no number, and why."""

    index: int
    pressure_mmhg: float
    t_inflate_s: float | None = None
    t_release_s: float | None = None
    code: str
    reason: str = ""


class StoredDrift(Stored):
    """The gauge drift the estimator took out."""

    model: str | None = None
    rate_mm_per_min: float
    rate_se_mm_per_min: float | None = None
    parts: int | None = None
    unloaded_s: float | None = None


class StoredStep(Stored):
    """A step of the circumference (a gauge slip, a movement) that was taken out."""

    time_s: float
    size_mm: float
    size_se_mm: float | None = None
    where: str | None = None
    cycle: int | None = None


class StoredParams(Stored):
    """The model constants the run used."""

    m: float | None = None
    m_range: Interval | None = None


class StoredCycle(Stored):
    """One analysed hold: its times on the recording's clock (s), its split and its numbers."""

    index: int
    pressure_mmhg: float
    t_inflate_s: float
    t_plateau_s: float
    t_release_s: float
    fit_start_s: float
    delta_c_undrained_mm: float
    delta_c_drained_mm: float
    slope_mm_per_min: float
    creep_detected: bool
    chi: float | None = None
    mu_kpa: float | None = None
    mu_kpa_eq20: float | None = None
    k_m2: float | None = None
    flags: list[str] = []
    measured_from: str | None = None
    delta_c_undrained_own_mm: float | None = None
    noise_mm: float | None = None
    mu_kpa_ci95: Interval | None = None
    mu_kpa_ci95_noise: Interval | None = None
    findings: list[StoredFinding] = []


class StoredEstimate(Stored):
    """The headline: μ with its 95 % interval and cycle; k likewise, or why not."""

    mu_kpa: float
    mu_kpa_eq20: float | None = None
    mu_kpa_ci95: Interval | None = None
    mu_cycle: int | None = None
    k_m2: float | None = None
    k_m2_ci95: Interval | None = None
    k_cycle: int | None = None
    k_status: str | None = None
    k_reason: str | None = None
    k_reason_code: str | None = None
    mu_kpa_ci95_noise: Interval | None = None
    k_m2_ci95_noise: Interval | None = None
    k_m2_upper95: float | None = None
    mu_kpa_ci95_parts: list[StoredPart] = []
    k_m2_ci95_parts: list[StoredPart] = []
    findings: list[StoredFinding] = []


class StoredAnalysis(Stored):
    """The whole stored result of one analysis run."""

    estimator_version: str | None = None
    recording: StoredRecording | None = None
    geometry: StoredGeometry | None = None
    params: StoredParams | None = None
    cycles: list[StoredCycle] = []
    result: StoredEstimate
    warnings: list[str] = []
    excluded_holds: list[StoredExcluded] = []
    drift: StoredDrift | None = None
    steps: list[StoredStep] = []
    findings: list[StoredFinding] = []

    @classmethod
    def read(cls, document: dict[str, Any] | None) -> StoredAnalysis | None:
        """The stored result, or None for a run without one (queued, running, failed)."""
        return None if document is None else cls.model_validate(document)

    def cycle(self, index: int | None) -> StoredCycle | None:
        return next((cycle for cycle in self.cycles if cycle.index == index), None)
