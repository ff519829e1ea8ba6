"""A run's headline numbers (μ, k and their 95 % intervals) from its queryable columns."""

from __future__ import annotations

from typing import Any, Protocol

from app.analysis.models import AnalysisRun


class HeadlineRow(Protocol):
    mu_kpa: float | None
    mu_ci95_low_kpa: float | None
    mu_ci95_high_kpa: float | None
    k_m2: float | None
    k_ci95_low_m2: float | None
    k_ci95_high_m2: float | None
    k_status: str | None


# The run's columns behind ``HeadlineRow``, to select them together.
HEADLINE_COLUMNS = (
    AnalysisRun.mu_kpa,
    AnalysisRun.mu_ci95_low_kpa,
    AnalysisRun.mu_ci95_high_kpa,
    AnalysisRun.k_m2,
    AnalysisRun.k_ci95_low_m2,
    AnalysisRun.k_ci95_high_m2,
    AnalysisRun.k_status,
)


def interval(low: float | None, high: float | None) -> tuple[float, float] | None:
    """Both ends, or none: half an interval means nothing."""
    return None if low is None or high is None else (low, high)


def headline_fields(row: HeadlineRow) -> dict[str, Any]:
    """The fields every measurement schema shares, from a row selected with the run's columns."""
    return {
        "mu_kpa": row.mu_kpa,
        "mu_ci95_kpa": interval(row.mu_ci95_low_kpa, row.mu_ci95_high_kpa),
        "k_m2": row.k_m2,
        "k_ci95_m2": interval(row.k_ci95_low_m2, row.k_ci95_high_m2),
        "k_status": row.k_status,
    }
