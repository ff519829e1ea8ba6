"""Which simulation of a calibration is running, read from the job's stored progress.

A calibration (``simulator.calibration.calibrate``) runs its simulations in fixed slots:
up to MAX_ITERATIONS for the fixed point of M and μ (it stops early once settled), then up
to UNCERTAINTY_SIMULATIONS for the model uncertainty of the calibrated values, and reports
its progress as (slot + fraction of the slot) / slots. The job stores that as the first
CALIBRATION_SHARE of its progress, the check of the calibrated values taking the rest,
so that the stored progress says which step i of n is running.
"""

from __future__ import annotations

import math

from simulator.calibration import MAX_ITERATIONS, UNCERTAINTY_SIMULATIONS

CALIBRATION_SHARE = 0.85  # of the progress bar; the check of the result takes the rest
SLOTS = MAX_ITERATIONS + UNCERTAINTY_SIMULATIONS


def calibration_step(progress: float) -> str:
    """The step a calibration at stored progress ``progress`` (0–1) is at, in words."""
    if progress >= CALIBRATION_SHARE:
        return "last simulation: checking the calibrated values against the recording"
    slot = min(SLOTS - 1, max(0, math.floor(progress / CALIBRATION_SHARE * SLOTS)))
    if slot < MAX_ITERATIONS:
        return (
            f"simulation {slot + 1} of {MAX_ITERATIONS}: finding M and μ "
            "(it stops early once they settle)"
        )
    return (
        f"simulation {slot - MAX_ITERATIONS + 1} of {UNCERTAINTY_SIMULATIONS}: "
        "the model uncertainty of the calibrated values"
    )


def check_step(progress: float) -> str:
    """The step of a plain check: its one simulation."""
    return f"simulation 1 of 1: {100 * progress:.0f} % of the simulated test"
