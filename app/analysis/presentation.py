"""A run as the analysis page and the report show it: headline, cycles, inputs, history.

Everything is read from the stored run (its parameters and the estimator's JSON result,
through ``StoredAnalysis``); nothing is recomputed, so the page shows exactly what was
stored and what the API answers. The inputs are named by the parameter list.
"""

from __future__ import annotations

import math
from typing import Any, Self

from app.analysis.findings import WORDS, seen_words
from app.analysis.headline import RunHeadline
from app.analysis.intervals import ShownIntervals, shown_intervals
from app.analysis.models import AnalysisRun
from app.analysis.result import StoredAnalysis, StoredCycle
from app.jobs.models import RunStatus
from app.recordings.parameters import BY_NAME, PARAMETERS, form_text
from app.web.numbers import DASH, format_number
from estimator.analysis import PAPER_M

GEOMETRY_DIGITS = 4  # radii to 0.1 mm

STATUS_WORDS = {
    RunStatus.QUEUED.value: "queued",
    RunStatus.RUNNING.value: "running",
    RunStatus.SUCCEEDED.value: "finished",
    RunStatus.FAILED.value: "failed",
}
STATUS_BADGES = {
    RunStatus.QUEUED.value: "badge-muted",
    RunStatus.RUNNING.value: "badge-warn",
    RunStatus.SUCCEEDED.value: "badge-ok",
    RunStatus.FAILED.value: "badge-error",
}


def cycle_name(stored: StoredAnalysis, index: int | None) -> str | None:
    """``"cycle 1 (50 mmHg)"`` for a cycle index of the result."""
    if index is None:
        return None
    cycle = stored.cycle(index)
    if cycle is None:
        return f"cycle {index + 1}"
    return f"cycle {index + 1} ({cycle.pressure_mmhg:.0f} mmHg)"


def m_words(m: float | None) -> str:
    """Which M the standard k was worked out with, in words."""
    if m is None or math.isclose(m, PAPER_M):
        return f"with the paper's M = {format_number(PAPER_M)}"
    return f"with the M given for this run, M = {format_number(m)}"


class AnalysisHeadline(RunHeadline):
    """The run's headline as the analysis page shows it: with μ by eq. 20, the cycle each
    number comes from, both intervals of each number with their parts, the M of k, and why
    k is not determinable with the largest k the data allow."""

    mu_eq20_kpa: float | None
    mu_cycle: str
    k_cycle: str | None
    k_reason: str | None
    k_reason_code: str | None = None
    k_reason_words: str | None = None
    k_upper95_m2: float | None = None
    m_words: str = ""
    mu_intervals: ShownIntervals | None = None
    k_intervals: ShownIntervals | None = None

    @classmethod
    def of(cls, stored: StoredAnalysis) -> Self:
        found = stored.result
        m = stored.params.m if stored.params is not None else None
        return cls(
            mu_kpa=found.mu_kpa,
            mu_ci95_kpa=found.mu_kpa_ci95,
            k_m2=found.k_m2,
            k_ci95_m2=found.k_m2_ci95,
            k_status=found.k_status,
            mu_eq20_kpa=found.mu_kpa_eq20,
            mu_cycle=cycle_name(stored, found.mu_cycle) or DASH,
            k_cycle=cycle_name(stored, found.k_cycle),
            k_reason=found.k_reason,
            k_reason_code=found.k_reason_code,
            k_reason_words=WORDS[found.k_reason_code].meaning
            if found.k_reason_code in WORDS
            else None,
            k_upper95_m2=found.k_m2_upper95,
            m_words=m_words(m),
            mu_intervals=shown_intervals(
                found.mu_kpa_ci95_noise, found.mu_kpa_ci95, found.mu_kpa_ci95_parts
            ),
            k_intervals=shown_intervals(
                found.k_m2_ci95_noise, found.k_m2_ci95, found.k_m2_ci95_parts
            )
            if found.k_m2 is not None
            else None,
        )


class CycleRow(StoredCycle):
    """One analysed cycle in the table, marked where the headline numbers come from."""

    gives_mu: bool
    gives_k: bool

    @property
    def number(self) -> int:
        return self.index + 1

    @property
    def finding_words(self) -> list[str]:
        """The hold's findings in a few words each (the older results' sentences as written)."""
        if self.findings:
            return [seen_words(f) for f in self.findings]
        return list(self.flags)


def cycle_rows(stored: StoredAnalysis) -> list[CycleRow]:
    found = stored.result
    return [
        CycleRow(
            **cycle.model_dump(),
            gives_mu=cycle.index == found.mu_cycle,
            gives_k=cycle.index == found.k_cycle,
        )
        for cycle in stored.cycles
    ]


def _with_unit(text: str, unit: str) -> str:
    return f"{text} {unit}" if unit and text != DASH else text


def shown_value(value: Any, unit: str = "") -> str:
    """A parameter on a record: ``30 mm``, a list as ``50, 80, 100 mmHg``, none as a dash."""
    if value is None:
        return DASH
    text = (
        ", ".join(form_text(item) for item in value)
        if isinstance(value, list | tuple)
        else (form_text(value))
    )
    return _with_unit(text, unit)


def parameter_rows(run: AnalysisRun) -> list[tuple[str, str]]:
    """The inputs the run used as (label, value with unit), and the radii they give."""
    rows = []
    for name, value in run.parameters.items():
        parameter = BY_NAME.get(name)
        if value is None or parameter is None:
            continue
        rows.append((parameter.shown.label, shown_value(value, parameter.shown.unit)))
    if run.parameters.get("pressures_mmhg") is None:
        rows.append((BY_NAME["pressures_mmhg"].shown.label, "from the pressure channel"))
    stored = StoredAnalysis.read(run.result)
    if stored is not None and stored.geometry is not None:
        rows.append(("R_e used", f"{format_number(stored.geometry.re_mm, GEOMETRY_DIGITS)} mm"))
        rows.append(("R₀ used", f"{format_number(stored.geometry.r0_mm, GEOMETRY_DIGITS)} mm"))
    return rows


def parameter_changes(parameters: dict[str, Any], uploaded: dict[str, Any]) -> str:
    """What a run changed from the parameters entered at upload, e.g. ``"M 0.3 → 0.25"``."""
    changed = []
    for parameter in PARAMETERS:
        before, after = uploaded.get(parameter.name), parameters.get(parameter.name)
        if before != after:
            changed.append(
                f"{parameter.short_label} {shown_value(before)} → "
                f"{shown_value(after, parameter.shown.unit)}"
            )
    return "; ".join(changed) or "as uploaded"


def history_rows(history: list[AnalysisRun]) -> list[dict[str, Any]]:
    """Every run of the recording, newest first, with what it changed from the upload."""
    uploaded = history[-1].parameters if history else {}
    return [
        {
            "run": run,
            "status": STATUS_WORDS.get(run.status, run.status),
            "badge": STATUS_BADGES.get(run.status, "badge-muted"),
            "changes": parameter_changes(run.parameters, uploaded),
        }
        for run in history
    ]


def status_url(recording_id: int, run_id: int) -> str:
    return f"/recordings/{recording_id}/runs/{run_id}/status"


def analysis_url(recording_id: int, run_id: int) -> str:
    return f"/recordings/{recording_id}?run={run_id}"


def progress_links(recording_id: int, run_id: int) -> dict[str, str]:
    """Where a queued run's progress is shown and polled, and where its result will be."""
    return {
        "progress_url": f"/recordings/{recording_id}/progress?run={run_id}",
        "status_url": status_url(recording_id, run_id),
        "analysis_url": analysis_url(recording_id, run_id),
    }
