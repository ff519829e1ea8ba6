"""A run as the analysis page and the report show it: headline, cycles, inputs, history.

Everything is read from the stored run (its parameters and the estimator's JSON
result); nothing is recomputed, so the page shows exactly what was stored and what
the API answers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.analysis.models import AnalysisRun, RunStatus
from app.analysis.parameters import AnalysisParameters
from app.web.numbers import format_number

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

# The inputs of a run as a clinician names them, with their units.
PARAMETER_LABELS = {
    "circumference_mm": ("Circumference C₀ (tape)", "mm"),
    "re_mm": ("Outer radius R_e", "mm"),
    "r0_mm": ("Core radius R₀", "mm"),
    "thickness_mm": ("Layer thickness R_e − R₀", "mm"),
    "b_mm": ("Drainage length b", "mm"),
    "chamber_width_mm": ("Chamber width W", "mm"),
    "test": ("Test", ""),
    "m": ("Calibration constant M", ""),
    "pressures_mmhg": ("Protocol pressures", "mmHg"),
}


@dataclass(frozen=True)
class Headline:
    """μ and k with their 95 % intervals and the cycle each comes from."""

    mu_kpa: float
    mu_eq20_kpa: float | None
    mu_ci95_kpa: tuple[float, float] | None
    mu_cycle: str
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_cycle: str | None
    k_reason: str | None


def cycle_name(cycles: list[dict[str, Any]], index: int | None) -> str | None:
    """``"cycle 1 (50 mmHg)"`` for a cycle index of the result."""
    for cycle in cycles:
        if cycle["index"] == index:
            return f"cycle {index + 1} ({cycle['pressure_mmhg']:.0f} mmHg)"
    return None if index is None else f"cycle {index + 1}"


def headline(result: dict[str, Any]) -> Headline:
    found, cycles = result["result"], result.get("cycles", [])
    return Headline(
        mu_kpa=found["mu_kpa"],
        mu_eq20_kpa=found.get("mu_kpa_eq20"),
        mu_ci95_kpa=_pair(found.get("mu_kpa_ci95")),
        mu_cycle=cycle_name(cycles, found.get("mu_cycle")) or "—",
        k_m2=found.get("k_m2"),
        k_ci95_m2=_pair(found.get("k_m2_ci95")),
        k_cycle=cycle_name(cycles, found.get("k_cycle")),
        k_reason=found.get("k_reason"),
    )


def cycle_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per analysed cycle, marking the cycles the headline numbers come from."""
    found = result["result"]
    return [
        {
            "number": cycle["index"] + 1,
            "pressure_mmhg": cycle["pressure_mmhg"],
            "delta_c_undrained_mm": cycle["delta_c_undrained_mm"],
            "delta_c_drained_mm": cycle["delta_c_drained_mm"],
            "chi": cycle["chi"],
            "mu_kpa": cycle["mu_kpa"],
            "mu_kpa_eq20": cycle["mu_kpa_eq20"],
            "k_m2": cycle["k_m2"],
            "creep_detected": cycle["creep_detected"],
            "flags": cycle.get("flags", []),
            "gives_mu": cycle["index"] == found.get("mu_cycle"),
            "gives_k": cycle["index"] == found.get("k_cycle"),
        }
        for cycle in result.get("cycles", [])
    ]


def parameter_rows(run: AnalysisRun) -> list[tuple[str, str]]:
    """The inputs the run used as (label, value with unit), and the radii they give."""
    rows = []
    for name, value in run.parameters.items():
        if value is None or name not in PARAMETER_LABELS:
            continue
        label, unit = PARAMETER_LABELS[name]
        rows.append((label, _with_unit(_text(value), unit)))
    if run.parameters.get("pressures_mmhg") is None:
        rows.append(("Protocol pressures", "from the pressure channel"))
    geometry = (run.result or {}).get("geometry")
    if geometry:
        rows.append(("R_e used", f"{format_number(geometry['re_mm'], GEOMETRY_DIGITS)} mm"))
        rows.append(("R₀ used", f"{format_number(geometry['r0_mm'], GEOMETRY_DIGITS)} mm"))
    return rows


def parameter_changes(parameters: dict[str, Any], uploaded: dict[str, Any]) -> str:
    """What a run changed from the parameters entered at upload, e.g. ``"M 0.3 → 0.25"``."""
    changed = []
    for name, (label, unit) in PARAMETER_LABELS.items():
        before, after = uploaded.get(name), parameters.get(name)
        if before != after:
            short = label.split(" (")[0]
            changed.append(f"{short} {_text(before)} → {_with_unit(_text(after), unit)}")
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


def reanalyse_values(run: AnalysisRun) -> dict[str, str]:
    """The re-analysis form, filled with the inputs of the run on show."""
    parameters = AnalysisParameters.model_validate(run.parameters)
    values = {
        name: "" if getattr(parameters, name) is None else _text(getattr(parameters, name))
        for name in ("circumference_mm", "re_mm", "r0_mm", "thickness_mm", "b_mm")
    }
    values["chamber_width_mm"] = _text(parameters.chamber_width_mm)
    values["m"] = _text(parameters.m)
    values["test"] = parameters.test.value
    pressures = parameters.pressures_mmhg
    values["pressures"] = "" if pressures is None else ",".join(_text(p) for p in pressures)
    return values


def _text(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return ", ".join(_text(item) for item in value)
    return str(value)


def _with_unit(text: str, unit: str) -> str:
    return f"{text} {unit}" if unit and text != "—" else text


def _pair(values: list[float] | None) -> tuple[float, float] | None:
    return (values[0], values[1]) if values else None
