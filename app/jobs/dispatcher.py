"""Handing committed rows to whatever runs their jobs: Celery, or threads in this process.

With a Redis URL the row id goes to Celery, on its kind's queue; without one (the
embedded mode) one background thread per queue in the web process runs the very same
job, so that analyses keep flowing while a long simulation runs. Either way a row is
dispatched only after its transaction has committed, so a worker never looks for a row
that does not exist yet; a row whose hand-over failed stays queued and the sweeper sends
it later.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta
from typing import Annotated

from celery import Celery
from fastapi import Depends, FastAPI, Request

from app.core.config import Settings
from app.core.db import session_factory, utcnow
from app.jobs.celery_config import QueueSettings, create_celery_app, queue_names
from app.jobs.kind import JobContext, JobKind
from app.jobs.quota import QueueQuota
from app.jobs.runner import INFRASTRUCTURE_ERRORS, run_claimed
from app.jobs.sweeper import SweepReport, sweep
from app.recordings.storage import RawFileStore

log = logging.getLogger(__name__)
_creating = threading.Lock()

# A row that has waited this long without being handed to a queue was missed.
DISPATCH_GRACE = timedelta(seconds=10)
# How long stopping waits for a sweep under way (one sweep is a few short transactions).
SWEEPER_JOIN_TIMEOUT_S = 30.0


class Dispatcher:
    """Sends row ids to their executor and records that they were sent."""

    def __init__(self, settings: Settings, kinds: Sequence[JobKind]) -> None:
        self.settings = settings
        self.kinds = tuple(kinds)
        self._registered = {kind.name: kind for kind in self.kinds}
        self.context = JobContext(
            sessions=session_factory(settings.database_url),
            store=RawFileStore(settings.data_dir),
            lease=timedelta(seconds=settings.job_lease_s),
        )

    def dispatch(self, kind: JobKind, row_ids: list[int]) -> list[int]:
        """Hand over each row; return those handed over (the others wait for the sweeper)."""
        kind = self.registered(kind)
        sent = []
        for row_id in row_ids:
            try:
                self._enqueue(kind, row_id)
            except Exception:
                log.exception("could not enqueue %s %s; the sweeper will retry", kind.noun, row_id)
                continue
            sent.append(row_id)
        try:
            with self.context.sessions() as session:
                kind.lifecycle.mark_dispatched(session, sent)
        except INFRASTRUCTURE_ERRORS:
            # The rows are queued and sent; unmarked, the sweeper only sends them once more.
            log.warning("could not mark %ss %s as sent; the sweeper will resend", kind.noun, sent)
        return sent

    def quota(self, kind: JobKind) -> QueueQuota:
        """A user's share of ``kind``'s queue, over every kind sent to it."""
        return QueueQuota.of(self.kinds, kind.queue, self.settings.simulations_per_user)

    def registered(self, kind: JobKind) -> JobKind:
        """The kind as the registry lists it, with its follow-up (a domain names its kind
        without knowing what the site has it followed by)."""
        try:
            return self._registered[kind.name]
        except KeyError:
            raise LookupError(f"no job kind {kind.name!r} is registered") from None

    def execute(self, kind: JobKind, row_id: int) -> str | None:
        """Run the job of one row (a worker's task, or a thread here), then queue its
        follow-up; the row's final status, or None when this delivery had nothing to do."""
        kind = self.registered(kind)
        status = run_claimed(kind, row_id, self.context)
        if status == "succeeded" and kind.follow_up is not None:
            try:
                follow_ups = kind.follow_up(self.context.sessions, self.settings, row_id)
            except INFRASTRUCTURE_ERRORS:
                log.warning("could not queue what follows %s %s", kind.noun, row_id)
                return status
            for queued in follow_ups:
                self.dispatch(queued.kind, list(queued.row_ids))
        return status

    def sweep(self) -> SweepReport:
        """One pass of the sweeper over every kind of job and the raw files."""
        return sweep(
            self.kinds,
            self.context.sessions,
            self.dispatch,
            stuck_after=lambda kind: timedelta(seconds=kind.time_limits(self.settings).hard_s),
            dispatch_grace=DISPATCH_GRACE,
            store=self.context.store,
        )

    def _enqueue(self, kind: JobKind, row_id: int) -> None:
        raise NotImplementedError

    def start(self) -> None:
        """Begin background duties (none unless the jobs run in this process)."""

    def stop(self) -> None:
        """End background duties."""


class CeleryDispatcher(Dispatcher):
    def __init__(self, settings: Settings, kinds: Sequence[JobKind]) -> None:
        super().__init__(settings, kinds)
        self.queues = QueueSettings()
        self.celery: Celery = create_celery_app(settings, kinds, self.queues, publisher=True)

    def _enqueue(self, kind: JobKind, row_id: int) -> None:
        self.celery.send_task(kind.task, args=[row_id], queue=self.queues.queue(kind.queue))


class InProcessDispatcher(Dispatcher):
    """Runs each queue's jobs one at a time on a background thread of its own (so that a
    long simulation never holds up an analysis), and sweeps on another."""

    def __init__(self, settings: Settings, kinds: Sequence[JobKind]) -> None:
        super().__init__(settings, kinds)
        self._executors = {
            queue: ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"chamberlab-{queue}")
            for queue in queue_names(self.kinds)
        }
        self._stopping = threading.Event()
        self._sweeper: threading.Thread | None = None

    def _enqueue(self, kind: JobKind, row_id: int) -> None:
        self._executors[kind.queue].submit(self._run, kind, row_id)

    def _run(self, kind: JobKind, row_id: int) -> None:
        try:
            self.execute(kind, row_id)
        except Exception:
            # An infrastructure error released the row; the next sweep resends it.
            log.exception("%s %s was interrupted", kind.noun, row_id)

    def start(self) -> None:
        """Recover what a previous process left behind, then sweep periodically."""
        if self._sweeper is not None:
            return
        with self.context.sessions() as session:
            # Only this process runs jobs, so a row still "running" at start is orphaned.
            for kind in self.kinds:
                kind.lifecycle.requeue_stuck(
                    session, running_since_before=utcnow(), every_running=True
                )
        self._sweeper = threading.Thread(
            target=self._sweep_periodically, name="chamberlab-sweeper", daemon=True
        )
        self._sweeper.start()

    def _sweep_periodically(self) -> None:
        while True:
            try:
                self.sweep()
            except Exception:
                log.exception("sweeping the job rows failed; trying again later")
            if self._stopping.wait(self.settings.sweeper_interval_s):
                return

    def stop(self) -> None:
        self._stopping.set()
        for executor in self._executors.values():
            executor.shutdown(wait=True, cancel_futures=True)
        # A sweep under way finishes first: its database may go right after this returns.
        if self._sweeper is not None:
            self._sweeper.join(timeout=SWEEPER_JOIN_TIMEOUT_S)

    def wait_idle(self) -> None:
        """Block until every job handed over so far has finished, and what they queued in
        turn (the queues are drained in the order of the kinds)."""
        for executor in self._executors.values():
            executor.submit(lambda: None).result()


def create_dispatcher(settings: Settings, kinds: Sequence[JobKind]) -> Dispatcher:
    if settings.redis_url:
        return CeleryDispatcher(settings, kinds)
    return InProcessDispatcher(settings, kinds)


def app_dispatcher(app: FastAPI) -> Dispatcher:
    """The app's dispatcher over its job kinds, created (and started) on first use."""
    with _creating:
        dispatcher: Dispatcher | None = getattr(app.state, "dispatcher", None)
        if dispatcher is None:
            dispatcher = create_dispatcher(app.state.settings, app.state.job_kinds)
            dispatcher.start()
            app.state.dispatcher = dispatcher
    return dispatcher


def request_dispatcher(request: Request) -> Dispatcher:
    """FastAPI dependency: the running app's dispatcher."""
    return app_dispatcher(request.app)


DispatcherDep = Annotated[Dispatcher, Depends(request_dispatcher)]
