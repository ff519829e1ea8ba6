"""The analysis a simulation builds on, reproduced from the stored raw file and the stored
parameters, and checked against the stored result (traceability: the simulation checks
exactly the numbers the clinician saw)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from app.analysis.models import AnalysisRun
from app.analysis.service import run_parameters
from app.recordings.models import Recording as RecordingRow
from app.recordings.storage import RawFileStore
from estimator.analysis import AnalysisResult, analyze
from estimator.io import ColumnMapping, read_recording
from estimator.recording import Recording

# The stored numbers are the estimator's own floats sent through JSON: a faithful
# re-analysis returns them to the last digit, a changed estimator does not.
REPRODUCTION_RTOL = 1e-9
HEADLINE_KEYS = ("mu_kpa", "k_m2")


class NotReproducedError(Exception):
    """The stored raw file and parameters no longer give the stored result."""


@dataclass(frozen=True)
class Reproduced:
    recording: Recording
    analysis: AnalysisResult


def reanalyse_stored(
    run: AnalysisRun,
    recording: RecordingRow,
    store: RawFileStore,
    progress: Callable[[float], None] | None = None,
) -> Reproduced:
    """The recording read from the store with its column map, analysed with the run's
    stored parameters. StoredFileError for a missing or changed file, EstimatorError when
    the estimator refuses it."""
    parameters = run_parameters(run)
    data = store.read(recording.storage_key, sha256=recording.sha256)
    mapping = ColumnMapping.parse(recording.column_map) if recording.column_map else None
    parsed = read_recording(
        data,
        filename=recording.original_filename,
        mapping=mapping,
        initial_circumference_mm=parameters.initial_circumference_mm(),
    )
    analysis = analyze(
        parsed, parameters.geometry(), parameters.estimator_params(), progress=progress
    )
    return Reproduced(recording=parsed, analysis=analysis)


def _same(stored: float | None, again: float | None) -> bool:
    if stored is None or again is None:
        return stored is again
    return math.isclose(stored, again, rel_tol=REPRODUCTION_RTOL, abs_tol=0.0)


def check_reproduced(run: AnalysisRun, analysis: AnalysisResult) -> None:
    """NotReproducedError, naming the number and the versions, unless the re-analysis gives
    the stored headline numbers."""
    stored = (run.result or {}).get("result") or {}
    again = analysis.result.to_json()
    for key in HEADLINE_KEYS:
        if not _same(stored.get(key), again.get(key)):
            raise NotReproducedError(
                f"the stored analysis (run {run.id}, estimator {run.estimator_version}) is not "
                f"reproduced by the re-analysis of its raw file: {key} was {stored.get(key)!r}, "
                f"now {again.get(key)!r}; re-analyse the recording before simulating it"
            )
