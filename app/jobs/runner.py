"""The job runner: claim a row, compute, store the result, and end the row whatever happens.

Celery's tasks and the in-process dispatcher both run a job through ``run_claimed``.
It claims the row first, so a second delivery of the same message does nothing; it
holds the row's lease by a heartbeat while it works (see heartbeat.py); it
always ends the row as succeeded or failed (or, on an infrastructure error or when the
worker is being stopped, hands it back to the queue), never leaving it running. A
database that goes away mid-job (a restart) is waited for: each write after the claim
is retried with growing pauses for about a minute, so that a finished result is not
thrown away for a few seconds without a connection.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import redis.exceptions
import sqlalchemy.exc
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.orm import Session

from app.jobs.deferred_stop import stop_deferred
from app.jobs.heartbeat import Heartbeat
from app.jobs.kind import JobContext, JobKind, Progress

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

T = TypeVar("T")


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


def run_claimed(kind: JobKind, row_id: int, context: JobContext) -> str | None:
    """Claim the row, compute and store its result; the final status, or None when the row
    was not queued (a second delivery) or its result could not be stored as this attempt."""
    with context.sessions() as session:
        attempt = kind.lifecycle.claim(session, row_id, lease=context.lease)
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

    heartbeat = Heartbeat(kind.lifecycle, context.sessions, row_id, attempt, context.lease)
    try:
        with heartbeat:
            result = kind.compute(row_id, context, progress_writer(context, progress, label))
            what = f"storing the result of {label}"
            # A stop arriving now waits until the stored result is also reported.
            with stop_deferred():
                stored = _write(context, what, kind.record_success, row_id, attempt, result)
                if stored:
                    log.info("%s succeeded (attempt %s)", label, attempt)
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
    return "succeeded" if stored else None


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


def _write(context: JobContext, what: str, write: Callable[..., bool], *args: Any) -> bool:
    """One of the row's writes (``write(session, *args)``) in its own retried transaction."""

    def step() -> bool:
        with context.sessions() as session:
            return write(session, *args)

    return with_database_retries(step, context.retry_delays_s, what)


def load_rows(context: JobContext, what: str, read: Callable[[Session], T]) -> T:
    """``read(session)`` in a retried transaction of its own, its rows detached for the job."""

    def step() -> T:
        with context.sessions() as session:
            rows = read(session)
            session.expunge_all()
        return rows

    return with_database_retries(step, context.retry_delays_s, what)


def progress_writer(
    context: JobContext, record: Callable[[Session, float], object], what: str
) -> Progress:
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
