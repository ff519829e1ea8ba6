"""The analysis job: a plain function that Celery and the in-process runner both call.

It claims its run first, so a second delivery of the same message does
nothing; it always ends the run as succeeded or failed (or, on an
infrastructure error, hands it back to the queue), never leaving it running.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import redis.exceptions
import sqlalchemy.exc
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.orm import Session, sessionmaker

from app.analysis import service as runs
from app.analysis.models import AnalysisRun
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore, StoredFileError
from estimator.analysis import analyze
from estimator.errors import EstimatorError
from estimator.io import ColumnMapping, read_recording
from estimator.version import __version__

log = logging.getLogger(__name__)

# Errors of the machinery around the job, worth retrying; anything else is final.
INFRASTRUCTURE_ERRORS: tuple[type[BaseException], ...] = (
    sqlalchemy.exc.OperationalError,
    sqlalchemy.exc.InterfaceError,
    redis.exceptions.ConnectionError,
    redis.exceptions.TimeoutError,
)

# Progress is written at most this often, so that polling clients see it move
# without the job spending its time on database writes.
PROGRESS_INTERVAL_S = 0.5


@dataclass(frozen=True)
class JobContext:
    """What a job needs from its surroundings: a database and the raw-file store."""

    sessions: sessionmaker[Session]
    store: RawFileStore


def analyse_run(run_id: int, context: JobContext) -> str | None:
    """Run the estimator for ``run_id``; return the final status, or None if already claimed."""
    with context.sessions() as session:
        attempt = runs.claim_run(session, run_id)
    if attempt is None:
        log.info("analysis run %s is not queued; nothing to do", run_id)
        return None
    try:
        result = _estimate(run_id, attempt, context)
        with context.sessions() as session:
            stored = runs.record_success(session, run_id, attempt, result)
    except (EstimatorError, StoredFileError) as error:
        return _fail(run_id, attempt, context, str(error))
    except SoftTimeLimitExceeded:
        return _fail(run_id, attempt, context, "the analysis took longer than its time limit")
    except INFRASTRUCTURE_ERRORS:
        _release(run_id, attempt, context)
        raise
    except Exception as error:
        # A bug, or a result the database refuses: retrying would fail the same way.
        log.exception("analysis run %s failed unexpectedly", run_id)
        message = f"internal error while analysing or storing the result ({type(error).__name__})"
        return _fail(run_id, attempt, context, message)
    return "succeeded" if stored else None


def _estimate(run_id: int, attempt: int, context: JobContext) -> dict:
    with context.sessions() as session:
        run = session.get(AnalysisRun, run_id)
        recording = session.get(Recording, run.recording_id)
        session.expunge_all()
    parameters = runs.run_parameters(run)
    data = context.store.read(recording.storage_key, sha256=recording.sha256)
    mapping = ColumnMapping.parse(recording.column_map) if recording.column_map else None
    parsed = read_recording(
        data,
        filename=recording.original_filename,
        mapping=mapping,
        initial_circumference_mm=parameters.initial_circumference_mm(),
    )
    result = analyze(
        parsed,
        parameters.geometry(),
        parameters.estimator_params(),
        progress=_progress_writer(run_id, attempt, context),
    )
    return result.to_json()


def _progress_writer(run_id: int, attempt: int, context: JobContext) -> Callable[[float], None]:
    last_written = [0.0]

    def write(fraction: float) -> None:
        now = time.monotonic()
        if now - last_written[0] < PROGRESS_INTERVAL_S:
            return
        last_written[0] = now
        with context.sessions() as session:
            runs.record_progress(session, run_id, attempt, fraction)

    return write


def _fail(run_id: int, attempt: int, context: JobContext, error: str) -> str | None:
    with context.sessions() as session:
        stored = runs.record_failure(session, run_id, attempt, error, estimator_version=__version__)
    return "failed" if stored else None


def _release(run_id: int, attempt: int, context: JobContext) -> None:
    """Hand the run back for a retry; if even that fails, the sweeper will do it."""
    try:
        with context.sessions() as session:
            runs.release_run(session, run_id, attempt)
    except INFRASTRUCTURE_ERRORS:
        log.warning("could not release analysis run %s; the sweeper will requeue it", run_id)
