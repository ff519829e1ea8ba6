"""A stored re-simulation's model check in words: the verdict of ``simulator.model_check``
from the stored curves, the analysis's measurement noise and its plateaus, with the numbers
it rests on for a details section."""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np

from app.analysis.result import StoredAnalysis
from app.simulations.result import StoredSimulation
from app.web.numbers import format_number
from estimator.units import M_PER_MM
from simulator.model_check import STRUCTURED_SHARE, ModelCheck, model_check, systematic_rms_m

VERDICT_WORDS = {
    "good": "good fit",
    "fair": "fair",
    "poor": "poor: the model does not explain this recording",
}
VERDICT_MEANING = {
    "good": "the simulated curve follows the recording to within the measurement noise.",
    "fair": "the model follows the recording, but misses it by more than the measurement noise.",
    "poor": "it misses the shape of the curve by more than a tenth of the drop; the numbers of "
    "this simulation, and a calibration made with the model, should not be relied on.",
}


@dataclass(frozen=True)
class ShownCheck:
    verdict: str
    words: str
    meaning: str
    structure: str
    details: tuple[tuple[str, str], ...]


def _noise_m(analysis: StoredAnalysis) -> float | None:
    noises = [c.noise_mm for c in analysis.cycles if c.noise_mm is not None and c.noise_mm > 0]
    return statistics.median(noises) * M_PER_MM if noises else None


def _values(stored: list[float | None]) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in stored], dtype=float)


def judged(stored: StoredSimulation, analysis: StoredAnalysis | None) -> ModelCheck | None:
    """The verdict, or None when the stored documents lack what it needs (older ones)."""
    check = stored.check
    noise = _noise_m(analysis) if analysis is not None else None
    if check.series is None or check.rmse_mm is None or noise is None or analysis is None:
        return None
    drop_mm = check.total_drop_mm
    if drop_mm is None and check.rmse_percent_of_drop:
        drop_mm = 100.0 * check.rmse_mm / check.rmse_percent_of_drop
    series = check.series
    simulated = np.array(
        [math.nan if v is None else v for v in series.simulated_circumference_change_mm]
    )
    measured = np.array(
        [math.nan if v is None else v for v in series.measured_circumference_change_mm]
    )
    windows = [(c.t_plateau_s, c.t_release_s) for c in analysis.cycles]
    rmse, smooth = systematic_rms_m(series.t_s, (simulated - measured) * M_PER_MM, windows)
    if not math.isfinite(smooth):
        return None
    # The smooth part's share of the decimated curve, carried onto the stored RMSE.
    share = smooth / rmse if rmse > 0 else 0.0
    rmse_m = check.rmse_mm * M_PER_MM
    return model_check(rmse_m, noise, share * rmse_m, (drop_mm or 0.0) * M_PER_MM)


def shown_check(stored: StoredSimulation, analysis: StoredAnalysis | None) -> ShownCheck | None:
    found = judged(stored, analysis)
    if found is None:
        return None
    mm = 1.0 / M_PER_MM
    structure = (
        "The misfit is systematic: the model misses the shape of the curve, it is not noise."
        if found.structured_share >= STRUCTURED_SHARE
        else "The misfit is mostly irregular, like noise (movement?), not a wrong shape."
    )
    details = (
        ("RMSE over the holds", f"{format_number(found.rmse_m * mm)} mm"),
        ("measurement noise", f"{format_number(found.noise_m * mm)} mm"),
        ("RMSE ÷ noise", f"{format_number(found.noise_ratio)}"),
        (
            "smooth (systematic) part of the misfit",
            f"{format_number(found.systematic_m * mm)} mm "
            f"({100 * found.structured_share:.0f} % of the RMSE)",
        ),
        (
            "RMSE as a share of the total drop",
            f"{100 * found.drop_share:.1f} %" if math.isfinite(found.drop_share) else "—",
        ),
    )
    return ShownCheck(
        verdict=found.verdict,
        words=VERDICT_WORDS[found.verdict],
        meaning=VERDICT_MEANING[found.verdict],
        structure=structure,
        details=details,
    )
