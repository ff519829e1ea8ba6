"""Handing committed runs to whatever executes them.

With a Redis URL the run id goes to Celery; without one (the embedded mode)
a single background thread in the web process runs the very same job
function. Either way the API calls ``dispatch`` only after its transaction
has committed, so a worker never looks for a run that does not exist yet; a
run whose hand-over failed stays queued and the sweeper sends it later.
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta

from celery import Celery
from fastapi import FastAPI, Request

from app.analysis import service as runs
from app.core.config import Settings
from app.core.db import session_factory, utcnow
from app.recordings.storage import RawFileStore
from worker.celery_app import create_celery_app, hard_time_limit_s
from worker.jobs import JobContext, analyse_run
from worker.queues import ANALYSIS_TASK, QueueSettings
from worker.sweeper import SweepReport, sweep

log = logging.getLogger(__name__)
_creating = threading.Lock()

# A run that has waited this long without being handed to a queue was missed.
DISPATCH_GRACE = timedelta(seconds=10)


class Dispatcher:
    """Sends run ids to their executor and records that they were sent."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.context = JobContext(
            sessions=session_factory(settings.database_url), store=RawFileStore(settings.data_dir)
        )

    def dispatch(self, run_ids: list[int]) -> list[int]:
        """Hand over each run; return those handed over (the others wait for the sweeper)."""
        sent = []
        for run_id in run_ids:
            try:
                self._enqueue(run_id)
            except Exception:
                log.exception("could not enqueue analysis run %s; the sweeper will retry", run_id)
                continue
            sent.append(run_id)
        with self.context.sessions() as session:
            runs.mark_dispatched(session, sent)
        return sent

    def sweep(self) -> SweepReport:
        return sweep(
            self.context.sessions,
            self.dispatch,
            stuck_after=timedelta(seconds=hard_time_limit_s(self.settings)),
            dispatch_grace=DISPATCH_GRACE,
            store=self.context.store,
        )

    def _enqueue(self, run_id: int) -> None:
        raise NotImplementedError

    def start(self) -> None:
        """Begin background duties (none unless the jobs run in this process)."""

    def stop(self) -> None:
        """End background duties."""


class CeleryDispatcher(Dispatcher):
    def __init__(self, settings: Settings) -> None:
        super().__init__(settings)
        self.queues = QueueSettings()
        self.celery: Celery = create_celery_app(settings, self.queues)

    def _enqueue(self, run_id: int) -> None:
        self.celery.send_task(ANALYSIS_TASK, args=[run_id], queue=self.queues.analysis_queue)


class InProcessDispatcher(Dispatcher):
    """Runs jobs one at a time on a background thread, and sweeps on another."""

    def __init__(self, settings: Settings) -> None:
        super().__init__(settings)
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="chamberlab-job")
        self._stopping = threading.Event()
        self._sweeper: threading.Thread | None = None

    def _enqueue(self, run_id: int) -> None:
        self._executor.submit(self._run, run_id)

    def _run(self, run_id: int) -> None:
        try:
            analyse_run(run_id, self.context)
        except Exception:
            # An infrastructure error released the run; the next sweep resends it.
            log.exception("analysis run %s was interrupted", run_id)

    def start(self) -> None:
        """Recover what a previous process left behind, then sweep periodically."""
        if self._sweeper is not None:
            return
        with self.context.sessions() as session:
            # Only this process runs jobs, so a run still "running" at start is orphaned.
            runs.requeue_stuck_runs(session, running_since_before=utcnow())
        self._sweeper = threading.Thread(
            target=self._sweep_periodically, name="chamberlab-sweeper", daemon=True
        )
        self._sweeper.start()

    def _sweep_periodically(self) -> None:
        while True:
            try:
                self.sweep()
            except Exception:
                log.exception("sweeping analysis runs failed; trying again later")
            if self._stopping.wait(self.settings.sweeper_interval_s):
                return

    def stop(self) -> None:
        self._stopping.set()
        self._executor.shutdown(wait=True, cancel_futures=True)

    def wait_idle(self) -> None:
        """Block until every job handed over so far has finished."""
        self._executor.submit(lambda: None).result()


def create_dispatcher(settings: Settings) -> Dispatcher:
    return CeleryDispatcher(settings) if settings.redis_url else InProcessDispatcher(settings)


def app_dispatcher(app: FastAPI) -> Dispatcher:
    """The app's dispatcher, created (and started) on first use."""
    with _creating:
        dispatcher = getattr(app.state, "dispatcher", None)
        if dispatcher is None:
            dispatcher = create_dispatcher(app.state.settings)
            dispatcher.start()
            app.state.dispatcher = dispatcher
    return dispatcher


def request_dispatcher(request: Request) -> Dispatcher:
    """FastAPI dependency: the running app's dispatcher."""
    return app_dispatcher(request.app)
