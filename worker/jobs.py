"""The analysis job: a plain function that Celery and the in-process runner both call.

It claims its run first, so a second delivery of the same message does
nothing; it always ends the run as succeeded or failed (or, on an
infrastructure error, hands it back to the queue), never leaving it running.
A database that goes away mid-job (a restart) is waited for: each write after
the claim is retried with growing pauses for about a minute, so that a
finished analysis is not thrown away for a few seconds without a connection.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import redis.exceptions
import sqlalchemy.exc
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.orm import Session, sessionmaker

from app.analysis import service as runs
from app.analysis.models import AnalysisRun
from app.jobs.lifecycle import RunLifecycle
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore, StoredFileError
from app.simulations.reproduction import reanalyse_stored
from estimator.errors import EstimatorError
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

# Pauses before each retry of a database step after the claim (about a minute in all).
DATABASE_RETRY_DELAYS_S = (0.5, 1.0, 2.0, 4.0, 8.0, 15.0, 30.0)

T = TypeVar("T")


@dataclass(frozen=True)
class JobContext:
    """What a job needs from its surroundings: a database and the raw-file store."""

    sessions: sessionmaker[Session]
    store: RawFileStore
    retry_delays_s: Sequence[float] = field(default=DATABASE_RETRY_DELAYS_S)


def with_database_retries(step: Callable[[], T], delays_s: Sequence[float], what: str) -> T:
    """``step()``, run again after each pause in ``delays_s`` while the database is unreachable.

    Every step is one short transaction of its own, so running it again is safe;
    the last error propagates once the pauses are used up.
    """
    for delay_s in delays_s:
        try:
            return step()
        except INFRASTRUCTURE_ERRORS as error:
            log.warning("%s failed (%s); retrying in %.1f s", what, type(error).__name__, delay_s)
            time.sleep(delay_s)
    return step()


@dataclass(frozen=True)
class JobKind:
    """What differs between the jobs that run claimed rows (analyses, simulations)."""

    noun: str  # "analysis run", in log lines and messages
    activity: str  # "analysing", in the message of an unexpected failure
    lifecycle: RunLifecycle
    compute: Callable[[int, JobContext, Callable[[float], None]], dict]
    record_success: Callable[[Session, int, int, dict], bool]
    final_errors: tuple[type[BaseException], ...]  # the input's fault: the row fails for good
    too_long: str  # the message when the soft time limit is reached
    version: dict[str, str]  # the code version stored with a failure


def run_claimed(kind: JobKind, row_id: int, context: JobContext) -> str | None:
    """Claim the row, compute and store its result; the final status, or None when the row
    was not queued (a second delivery) or its result could not be stored as this attempt."""
    with context.sessions() as session:
        attempt = kind.lifecycle.claim(session, row_id)
    if attempt is None:
        log.info("%s %s is not queued; nothing to do", kind.noun, row_id)
        return None
    label = f"{kind.noun} {row_id}"

    def progress(session: Session, fraction: float) -> object:
        return kind.lifecycle.progress(session, row_id, attempt, fraction)

    def fail(error: str) -> str | None:
        def record(session: Session) -> bool:
            return kind.lifecycle.fail(session, row_id, attempt, error, **kind.version)

        return "failed" if _write(context, f"recording the failure of {label}", record) else None

    def release_once() -> None:
        with context.sessions() as session:
            kind.lifecycle.release(session, row_id, attempt)

    try:
        result = kind.compute(row_id, context, progress_writer(context, progress, label))
        what = f"storing the result of {label}"
        stored = _write(context, what, kind.record_success, row_id, attempt, result)
    except kind.final_errors as error:
        return fail(str(error))
    except SoftTimeLimitExceeded:
        return fail(kind.too_long)
    except INFRASTRUCTURE_ERRORS:
        try:
            _write(context, f"releasing {label}", kind.lifecycle.release, row_id, attempt)
        except INFRASTRUCTURE_ERRORS:
            log.warning("could not release %s; the sweeper will requeue it", label)
        raise
    except Exception as error:
        stop_if_shutting_down(error, release_once)
        # A bug, or a result the database refuses: retrying would fail the same way.
        log.exception("%s failed unexpectedly", label)
        return fail(
            f"internal error while {kind.activity} or storing the result ({type(error).__name__})"
        )
    if stored:
        log.info("%s succeeded (attempt %s)", label, attempt)
        return "succeeded"
    return None


def analyse_run(run_id: int, context: JobContext) -> str | None:
    """Run the estimator for ``run_id``; return the final status, or None if already claimed."""
    return run_claimed(ANALYSIS_JOB, run_id, context)


def shutdown_signal(error: BaseException) -> BaseException | None:
    """The SystemExit or KeyboardInterrupt behind ``error``: the worker process is being
    stopped (e.g. Celery cancels running tasks when the broker goes away), and a driver
    error raised while cleaning up after the signal can hide it."""
    seen: set[int] = set()
    current: BaseException | None = error
    while current is not None and id(current) not in seen:
        if isinstance(current, SystemExit | KeyboardInterrupt):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


def stop_if_shutting_down(error: BaseException, release: Callable[[], object]) -> None:
    """Re-raise the stop behind ``error`` after one quick try to hand the row back: the job
    did not fail, it was interrupted, and is redelivered (or swept) to run again."""
    stop = shutdown_signal(error)
    if stop is None:
        return
    try:
        release()
    except Exception:
        log.warning("could not hand the interrupted job back; the sweeper will requeue it")
    raise stop from error


def _write(context: JobContext, what: str, write: Callable[..., bool], *args: object) -> bool:
    """One of the run's writes (``write(session, *args)``) in its own retried transaction."""

    def step() -> bool:
        with context.sessions() as session:
            return write(session, *args)

    return with_database_retries(step, context.retry_delays_s, what)


def _load(run_id: int, context: JobContext) -> tuple[AnalysisRun, Recording]:
    def step() -> tuple[AnalysisRun, Recording]:
        with context.sessions() as session:
            run = session.get(AnalysisRun, run_id)
            recording = session.get(Recording, run.recording_id)
            session.expunge_all()
        return run, recording

    return with_database_retries(step, context.retry_delays_s, f"loading run {run_id}")


def estimate_run(
    run_id: int, context: JobContext, progress: Callable[[float], None] | None = None
) -> dict:
    """The estimator's JSON for the run's stored raw file and stored parameters.

    The job stores exactly this; calling it again later reproduces a stored result.
    """
    run, recording = _load(run_id, context)
    return reanalyse_stored(run, recording, context.store, progress).analysis.to_json()


def progress_writer(
    context: JobContext, record: Callable[[Session, float], object], what: str
) -> Callable[[float], None]:
    """A progress callback that writes at most every PROGRESS_INTERVAL_S, and shrugs off a
    database that cannot take the write: progress only informs the waiting client."""
    last_written = [0.0]

    def write(fraction: float) -> None:
        now = time.monotonic()
        if now - last_written[0] < PROGRESS_INTERVAL_S:
            return
        last_written[0] = now
        try:
            with context.sessions() as session:
                record(session, fraction)
        except INFRASTRUCTURE_ERRORS:
            log.warning("could not record the progress of %s", what)

    return write


ANALYSIS_JOB = JobKind(
    noun="analysis run",
    activity="analysing",
    lifecycle=runs.LIFECYCLE,
    compute=estimate_run,
    record_success=runs.record_success,
    final_errors=(EstimatorError, StoredFileError),
    too_long="the analysis took longer than its time limit",
    version={"estimator_version": __version__},
)
