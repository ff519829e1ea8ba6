"""The simulation job: a plain function that Celery and the in-process runner both call.

Like the analysis job it claims its row first, so a second delivery of the same message
does nothing, and it always ends the row as succeeded or failed (or, on an
infrastructure error, hands it back to the queue). It first reproduces the analysis it
checks from the stored raw file and parameters and refuses to go on if the numbers
differ; the analysis run itself is only read.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.recordings.models import Recording
from app.recordings.storage import StoredFileError
from app.simulations import service as simulations
from app.simulations.models import SimulationRun
from app.simulations.outcome import simulation_result
from app.simulations.parameters import SimulationParameters
from app.simulations.reproduction import NotReproducedError, check_reproduced, reanalyse_stored
from estimator.errors import EstimatorError
from simulator.errors import SimulatorError
from simulator.version import __version__
from worker.jobs import (
    INFRASTRUCTURE_ERRORS,
    JobContext,
    progress_writer,
    stop_if_shutting_down,
)
from worker.jobs import with_database_retries as retried

log = logging.getLogger(__name__)
LIFECYCLE = simulations.LIFECYCLE
FINAL_ERRORS = (SimulatorError, EstimatorError, StoredFileError, NotReproducedError)


def simulate_run(simulation_id: int, context: JobContext) -> str | None:
    """Run the simulation ``simulation_id``; the final status, or None if already claimed."""
    with context.sessions() as session:
        attempt = LIFECYCLE.claim(session, simulation_id)
    if attempt is None:
        log.info("simulation run %s is not queued; nothing to do", simulation_id)
        return None
    try:
        result = compute(simulation_id, context, _progress_writer(simulation_id, attempt, context))
        stored = _write(context, simulations.record_success, simulation_id, attempt, result)
    except FINAL_ERRORS as error:
        return _fail(simulation_id, attempt, context, str(error))
    except SoftTimeLimitExceeded:
        return _fail(
            simulation_id, attempt, context, "the simulation took longer than its time limit"
        )
    except INFRASTRUCTURE_ERRORS:
        _release(simulation_id, attempt, context)
        raise
    except Exception as error:
        stop_if_shutting_down(error, lambda: _release_once(simulation_id, attempt, context))
        # A bug, or a result the database refuses: retrying would fail the same way.
        log.exception("simulation run %s failed unexpectedly", simulation_id)
        message = f"internal error while simulating or storing the result ({type(error).__name__})"
        return _fail(simulation_id, attempt, context, message)
    if stored:
        log.info("simulation run %s succeeded (attempt %s)", simulation_id, attempt)
        return "succeeded"
    return None


def _load(simulation_id: int, context: JobContext):
    def step() -> tuple[SimulationRun, AnalysisRun, Recording]:
        with context.sessions() as session:
            row = session.get(SimulationRun, simulation_id)
            run = session.get(AnalysisRun, row.analysis_run_id)
            recording = session.get(Recording, run.recording_id)
            session.expunge_all()
        return row, run, recording

    return retried(step, context.retry_delays_s, f"loading simulation run {simulation_id}")


def compute(
    simulation_id: int, context: JobContext, progress: Callable[[float], None] | None = None
) -> dict:
    """The simulator's JSON for the simulation's analysis run, reproduced and checked first."""
    row, run, recording = _load(simulation_id, context)
    parameters = SimulationParameters.model_validate(row.parameters)
    reproduced = reanalyse_stored(run, recording, context.store)
    check_reproduced(run, reproduced.analysis)
    return simulation_result(reproduced, parameters, progress)


def _write(context: JobContext, write: Callable[..., bool], simulation_id: int, *args) -> bool:
    def step() -> bool:
        with context.sessions() as session:
            return write(session, simulation_id, *args)

    return retried(step, context.retry_delays_s, f"writing simulation run {simulation_id}")


def _progress_writer(simulation_id: int, attempt: int, context: JobContext):
    return progress_writer(
        context,
        lambda session, fraction: LIFECYCLE.progress(session, simulation_id, attempt, fraction),
        f"simulation run {simulation_id}",
    )


def _fail(simulation_id: int, attempt: int, context: JobContext, error: str) -> str | None:
    def record(session: Session, run_id: int) -> bool:
        return simulations.record_failure(
            session, run_id, attempt, error, simulator_version=__version__
        )

    return "failed" if _write(context, record, simulation_id) else None


def _release_once(simulation_id: int, attempt: int, context: JobContext) -> None:
    with context.sessions() as session:
        LIFECYCLE.release(session, simulation_id, attempt)


def _release(simulation_id: int, attempt: int, context: JobContext) -> None:
    """Hand the row back for a retry; if even that fails, the sweeper will do it."""
    try:
        _write(context, LIFECYCLE.release, simulation_id, attempt)
    except INFRASTRUCTURE_ERRORS:
        log.warning(
            "could not release simulation run %s; the sweeper will requeue it", simulation_id
        )
