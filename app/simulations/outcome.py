"""What a simulation run computes from the reproduced analysis: the re-simulation of the
test (kind "check"), or the calibration of M and μ followed by the re-simulation with the
calibrated values (kind "calibration"), as the JSON the row stores."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.analysis.job import Reanalysed
from app.simulations.models import SimulationKind
from app.simulations.parameters import SimulationParameters
from app.simulations.steps import CALIBRATION_SHARE
from simulator.calibration import NO_CREEP_PERMEABILITY_M2, calibrate
from simulator.replay import resimulate
from simulator.version import __version__

MAX_SERIES_POINTS = 5000  # charts draw this many; the full curve stays in the raw file

Progress = Callable[[float], None]


def decimated_series(series: dict[str, list[float]], max_points: int = MAX_SERIES_POINTS):
    """Every series at the same evenly spaced samples, at most ``max_points`` of them (the
    first and the last kept), so that the stored curves stay small enough to draw."""
    n = len(series["t_s"])
    if n <= max_points:
        return series
    keep = np.unique(np.linspace(0, n - 1, max_points).round().astype(int))
    return {name: np.asarray(values)[keep].tolist() for name, values in series.items()}


def _check_json(check: dict[str, Any]) -> dict[str, Any]:
    return check | {"series": decimated_series(check["series"])}


def _scaled(progress: Progress | None, start: float, share: float) -> Progress | None:
    if progress is None:
        return None
    return lambda fraction: progress(start + share * fraction)


def simulation_result(
    reproduced: Reanalysed, parameters: SimulationParameters, progress: Progress | None = None
) -> dict[str, Any]:
    """The stored JSON: ``check`` (the re-simulation beside the measured curve) and, for a
    calibration, ``calibration``. SimulatorError (SimulationFailedError with the residual
    and the time of the failing step) when a simulation cannot be run or does not converge."""
    start = time.perf_counter()
    skin, limits = parameters.skin(), parameters.limits()
    analysis, recording = reproduced.analysis, reproduced.recording
    model, mesh = parameters.model, parameters.mesh
    if parameters.kind == SimulationKind.CHECK:
        check = resimulate(
            analysis,
            recording,
            progress=progress,
            limits=limits,
            skin=skin,
            model=model,
            mesh=mesh,
        )
        return _finite(
            {
                "simulator_version": __version__,
                "kind": "check",
                "check": _check_json(check.to_json()),
            }
        )
    calibration = calibrate(
        analysis,
        recording,
        progress=_scaled(progress, 0.0, CALIBRATION_SHARE),
        limits=limits,
        skin=skin,
        model=model,
        mesh=mesh,
    )
    check = resimulate(
        analysis,
        recording,
        shear_modulus_pa=calibration.mu_pa,
        permeability_m2=calibration.k_m2
        if calibration.k_m2 is not None
        else NO_CREEP_PERMEABILITY_M2,
        progress=_scaled(progress, CALIBRATION_SHARE, 1.0 - CALIBRATION_SHARE),
        limits=limits.after(time.perf_counter() - start),
        skin=skin,
        model=model,
        mesh=mesh,
    )
    return _finite(
        {
            "simulator_version": __version__,
            "kind": "calibration",
            "calibration": calibration.to_json(),
            "check": _check_json(check.to_json()),
        }
    )


def _finite(document: Any) -> Any:
    """NaN has no JSON (PostgreSQL refuses it): a number the simulator could not give is
    null, wherever it sits in the document."""
    if isinstance(document, float):
        return document if math.isfinite(document) else None
    if isinstance(document, dict):
        return {key: _finite(value) for key, value in document.items()}
    if isinstance(document, list | tuple):
        return [_finite(value) for value in document]
    return document
