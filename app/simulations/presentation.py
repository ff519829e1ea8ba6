"""Simulations as the analysis page shows them: the calibrated values beside the standard
ones, the per-hold comparison, the history. Read from the stored rows only, their results
through ``StoredSimulation``."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from app.analysis.headline import Headline, interval
from app.analysis.presentation import STATUS_BADGES, STATUS_WORDS, m_words
from app.jobs.models import RunStatus
from app.simulations.models import SimulationKind, SimulationRun
from app.simulations.parameters import SimulationParameters
from app.simulations.result import ComparedHold, StoredPart, StoredSimulation
from app.simulations.steps import calibration_step, check_step
from simulator.model_uncertainty import PART_TEXT, IntervalPart, dominant_text

KIND_WORDS = {
    SimulationKind.CHECK.value: "check against the model",
    SimulationKind.CALIBRATION.value: "calibration of M and μ",
}


class CalibratedPart(BaseModel):
    """One reason for a calibrated value's uncertainty, in words, with its range."""

    words: str
    basis: str
    low: float
    high: float


def calibrated_parts(parts: list[StoredPart]) -> list[CalibratedPart]:
    return [
        CalibratedPart(words=PART_TEXT.get(p.name, p.name), basis=p.basis, low=p.low, high=p.high)
        for p in parts
    ]


def dominant_words(stored_text: str | None, parts: list[StoredPart], quantity: str) -> str:
    """What dominates the interval, as the simulator said it (or from the parts)."""
    if stored_text:
        return stored_text
    return dominant_text([IntervalPart(p.name, p.low, p.high, p.basis) for p in parts], quantity)


CALIBRATED_WORDS = "this model's calibration"


class Calibrated(Headline):
    """The calibrated values of one calibration, with what they replace, their model-form
    uncertainty in parts and what dominates each interval."""

    mu_factor: float | None
    k_reason: str | None
    m: float | None
    standard_m: float | None
    skin_modulus_mpa: float | None
    converged: bool
    iterations: int
    standard_k_words: str
    calibrated_k_words: str
    simulator_version: str | None
    mu_parts: list[CalibratedPart]
    k_parts: list[CalibratedPart]
    mu_dominant: str
    k_dominant: str


def calibrated(row: SimulationRun) -> Calibrated | None:
    stored = StoredSimulation.read(row.result)
    if row.kind != SimulationKind.CALIBRATION.value or stored is None:
        return None
    calibration = stored.calibration
    if calibration is None:
        return None
    return Calibrated(
        mu_kpa=row.mu_calibrated_kpa,
        mu_ci95_kpa=interval(row.mu_calibrated_ci95_low_kpa, row.mu_calibrated_ci95_high_kpa),
        k_m2=row.k_calibrated_m2,
        k_ci95_m2=interval(row.k_calibrated_ci95_low_m2, row.k_calibrated_ci95_high_m2),
        mu_factor=calibration.mu_factor,
        k_reason=calibration.k_reason,
        m=row.m_calibrated,
        standard_m=calibration.standard_m,
        skin_modulus_mpa=calibration.skin.youngs_modulus_mpa if calibration.skin else None,
        converged=calibration.converged,
        iterations=len(calibration.iterations),
        standard_k_words=m_words(calibration.standard_m),
        calibrated_k_words=CALIBRATED_WORDS,
        simulator_version=row.simulator_version or stored.simulator_version,
        mu_parts=calibrated_parts(calibration.mu_parts_kpa),
        k_parts=calibrated_parts(calibration.k_parts_m2),
        mu_dominant=dominant_words(calibration.mu_dominant_text, calibration.mu_parts_kpa, "μ"),
        k_dominant=dominant_words(calibration.k_dominant_text, calibration.k_parts_m2, "k"),
    )


# What a physics warning of the simulator means for the result, by what it says.
WARNING_MEANINGS = (
    (
        "compacted beyond its fluid content",
        "there the model presses out fluid the tissue does not hold, so its slow creep is "
        "too fast; the simulated curve, and a calibrated M and k made with it, should not be "
        "relied on",
    ),
)
WARNING_MEANING = "the simulation left the range where the model is valid; read it with care"


def physics_warnings(row: SimulationRun) -> list[tuple[str, str]]:
    """Each physics warning of the simulation with what it means for the result."""
    stored = StoredSimulation.read(row.result)
    if stored is None:
        return []
    return [
        (
            text,
            next((meaning for key, meaning in WARNING_MEANINGS if key in text), WARNING_MEANING),
        )
        for text in stored.check.warnings
    ]


def progress_step(row: SimulationRun) -> str | None:
    """Which simulation a running job is at, in words (None before it runs)."""
    if row.status != RunStatus.RUNNING.value:
        return None
    if row.kind == SimulationKind.CALIBRATION.value:
        return calibration_step(row.progress)
    return check_step(row.progress)


class HoldRow(ComparedHold):
    """One analysed hold of the comparison table."""

    @property
    def number(self) -> int:
        return self.index + 1


def hold_rows(row: SimulationRun) -> list[HoldRow]:
    """Per analysed hold: the undrained (u_eu) and drained (u_ed) inward displacement,
    measured and simulated, in mm."""
    stored = StoredSimulation.read(row.result)
    holds = stored.check.holds if stored is not None else []
    return [HoldRow(**hold.model_dump()) for hold in holds]


def model_words(row: SimulationRun) -> str:
    """What the simulation ran with, e.g. "finite-strain model, default mesh, skin 0.25 MPa"."""
    parameters = SimulationParameters.model_validate(row.parameters)
    model = "finite-strain" if parameters.model == "finite" else "linear"
    return (
        f"{model} model, {parameters.mesh} mesh, skin "
        f"{parameters.skin_modulus_mpa:g} MPa, {parameters.skin_thickness_mm:g} mm"
    )


def history_rows(rows: list[SimulationRun]) -> list[dict[str, Any]]:
    return [
        {
            "row": row,
            "kind": KIND_WORDS.get(row.kind, row.kind),
            "status": STATUS_WORDS.get(row.status, row.status),
            "badge": STATUS_BADGES.get(row.status, "badge-muted"),
            "inputs": model_words(row),
            "version": row.simulator_version or "—",
        }
        for row in rows
    ]
