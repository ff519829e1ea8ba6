"""Simulations as the analysis page shows them: the calibrated values beside the standard
ones, the per-hold comparison, the history. Read from the stored rows only."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.analysis.headline import interval
from app.analysis.models import RunStatus
from app.analysis.presentation import STATUS_BADGES, STATUS_WORDS
from app.simulations.models import SimulationKind, SimulationRun

KIND_WORDS = {
    SimulationKind.CHECK.value: "check against the model",
    SimulationKind.CALIBRATION.value: "calibration of M and μ",
}
FINISHED = frozenset({RunStatus.SUCCEEDED.value, RunStatus.FAILED.value})


@dataclass(frozen=True)
class Calibrated:
    """The calibrated values of one calibration, with what they replace."""

    mu_kpa: float | None
    mu_ci95_kpa: tuple[float, float] | None
    mu_factor: float | None
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_reason: str | None
    m: float | None
    standard_m: float | None
    skin_modulus_mpa: float | None
    converged: bool
    iterations: int


def calibrated(row: SimulationRun) -> Calibrated | None:
    if row.kind != SimulationKind.CALIBRATION.value or not row.result:
        return None
    calibration = row.result["calibration"]
    skin = calibration.get("skin") or {}
    return Calibrated(
        mu_kpa=row.mu_calibrated_kpa,
        mu_ci95_kpa=interval(row.mu_calibrated_ci95_low_kpa, row.mu_calibrated_ci95_high_kpa),
        mu_factor=calibration.get("mu_factor"),
        k_m2=row.k_calibrated_m2,
        k_ci95_m2=interval(row.k_calibrated_ci95_low_m2, row.k_calibrated_ci95_high_m2),
        k_reason=calibration.get("k_reason"),
        m=row.m_calibrated,
        standard_m=calibration.get("standard_m"),
        skin_modulus_mpa=skin.get("youngs_modulus_mpa"),
        converged=bool(calibration.get("converged")),
        iterations=len(calibration.get("iterations", [])),
    )


def hold_rows(row: SimulationRun) -> list[dict[str, Any]]:
    """Per analysed hold: the undrained (u_eu) and drained (u_ed) inward displacement,
    measured and simulated, in mm."""
    return [
        {
            "number": hold["index"] + 1,
            "pressure_mmhg": hold["pressure_mmhg"],
            "measured_u_eu_mm": hold["measured_u_eu_mm"],
            "simulated_u_eu_mm": hold["simulated_u_eu_mm"],
            "measured_u_ed_mm": hold["measured_u_ed_mm"],
            "simulated_u_ed_mm": hold["simulated_u_ed_mm"],
        }
        for hold in (row.result or {}).get("check", {}).get("holds", [])
    ]


def model_words(row: SimulationRun) -> str:
    """What the simulation ran with, e.g. "finite-strain model, default mesh, skin 0.25 MPa"."""
    parameters = row.parameters
    model = "finite-strain" if parameters.get("model") == "finite" else "linear"
    return (
        f"{model} model, {parameters.get('mesh', 'default')} mesh, skin "
        f"{parameters.get('skin_modulus_mpa', 0.25):g} MPa, "
        f"{parameters.get('skin_thickness_mm', 1.0):g} mm"
    )


def history_rows(rows: list[SimulationRun]) -> list[dict[str, Any]]:
    return [
        {
            "row": row,
            "kind": KIND_WORDS.get(row.kind, row.kind),
            "status": STATUS_WORDS.get(row.status, row.status),
            "badge": STATUS_BADGES.get(row.status, "badge-muted"),
            "inputs": model_words(row),
        }
        for row in rows
    ]


def status_json(row: SimulationRun) -> dict[str, Any]:
    """What the progress bar polls: state only, no clinical numbers."""
    return {
        "status": row.status,
        "progress": row.progress,
        "error": row.error,
        "finished": row.status in FINISHED,
    }
