"""Handing committed runs to whatever executes them.

With a Redis URL the run id goes to Celery; without one (the embedded mode)
a single background thread in the web process runs the very same job
function, and a second one runs the simulations, so that analyses keep flowing
while a long simulation runs. Either way the API calls ``dispatch`` (or
``dispatch_simulations``) only after its transaction has committed, so a worker
never looks for a run that does not exist yet; a run whose hand-over failed
stays queued and the sweeper sends it later.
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
from app.simulations.automatic import queue_automatic_simulation
from app.simulations.service import LIFECYCLE as SIMULATIONS
from app.simulations.sweeping import sweep_simulations
from worker.celery_app import create_celery_app, hard_time_limit_s, simulation_time_limits_s
from worker.jobs import INFRASTRUCTURE_ERRORS, JobContext, analyse_run
from worker.queues import ANALYSIS_TASK, SIMULATION_TASK, QueueSettings
from worker.simulation_jobs import simulate_run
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
        try:
            with self.context.sessions() as session:
                runs.mark_dispatched(session, sent)
        except INFRASTRUCTURE_ERRORS:
            # The runs are queued and sent; unmarked, the sweeper only sends them once more.
            log.warning("could not mark analysis runs %s as sent; the sweeper will resend", sent)
        return sent

    def dispatch_simulations(self, simulation_ids: list[int]) -> list[int]:
        """Hand over each simulation run; return those handed over (the others wait for the
        sweeper)."""
        sent = []
        for simulation_id in simulation_ids:
            try:
                self._enqueue_simulation(simulation_id)
            except Exception:
                log.exception(
                    "could not enqueue simulation run %s; the sweeper will retry", simulation_id
                )
                continue
            sent.append(simulation_id)
        try:
            with self.context.sessions() as session:
                SIMULATIONS.mark_dispatched(session, sent)
        except INFRASTRUCTURE_ERRORS:
            log.warning("could not mark simulation runs %s as sent; the sweeper will resend", sent)
        return sent

    def after_analysis(self, run_id: int) -> None:
        """Queue the simulation the site asks for after every succeeded analysis (if any)."""
        try:
            simulation_id = queue_automatic_simulation(
                self.context.sessions, run_id, self.settings.auto_simulation
            )
        except INFRASTRUCTURE_ERRORS:
            log.warning("could not queue the automatic simulation of analysis run %s", run_id)
            return
        if simulation_id is not None:
            self.dispatch_simulations([simulation_id])

    def sweep(self) -> SweepReport:
        report = sweep(
            self.context.sessions,
            self.dispatch,
            stuck_after=timedelta(seconds=hard_time_limit_s(self.settings)),
            dispatch_grace=DISPATCH_GRACE,
            store=self.context.store,
        )
        sweep_simulations(
            self.context.sessions,
            self.dispatch_simulations,
            stuck_after=timedelta(seconds=simulation_time_limits_s()[1]),
            dispatch_grace=DISPATCH_GRACE,
        )
        return report

    def _enqueue(self, run_id: int) -> None:
        raise NotImplementedError

    def _enqueue_simulation(self, simulation_id: int) -> None:
        raise NotImplementedError

    def start(self) -> None:
        """Begin background duties (none unless the jobs run in this process)."""

    def stop(self) -> None:
        """End background duties."""


class CeleryDispatcher(Dispatcher):
    def __init__(self, settings: Settings) -> None:
        super().__init__(settings)
        self.queues = QueueSettings()
        self.celery: Celery = create_celery_app(settings, self.queues, publisher=True)

    def _enqueue(self, run_id: int) -> None:
        self.celery.send_task(ANALYSIS_TASK, args=[run_id], queue=self.queues.analysis_queue)

    def _enqueue_simulation(self, simulation_id: int) -> None:
        self.celery.send_task(
            SIMULATION_TASK, args=[simulation_id], queue=self.queues.simulation_queue
        )


class InProcessDispatcher(Dispatcher):
    """Runs analyses one at a time on a background thread, simulations one at a time on
    another (so that a long simulation never holds up an analysis), and sweeps on a third."""

    def __init__(self, settings: Settings) -> None:
        super().__init__(settings)
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="chamberlab-job")
        self._simulations = ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="chamberlab-simulation"
        )
        self._stopping = threading.Event()
        self._sweeper: threading.Thread | None = None

    def _enqueue(self, run_id: int) -> None:
        self._executor.submit(self._run, run_id)

    def _enqueue_simulation(self, simulation_id: int) -> None:
        self._simulations.submit(self._simulate, simulation_id)

    def _run(self, run_id: int) -> None:
        try:
            status = analyse_run(run_id, self.context)
        except Exception:
            # An infrastructure error released the run; the next sweep resends it.
            log.exception("analysis run %s was interrupted", run_id)
            return
        if status == "succeeded":
            self.after_analysis(run_id)

    def _simulate(self, simulation_id: int) -> None:
        try:
            simulate_run(simulation_id, self.context)
        except Exception:
            # An infrastructure error released the row; the next sweep resends it.
            log.exception("simulation run %s was interrupted", simulation_id)

    def start(self) -> None:
        """Recover what a previous process left behind, then sweep periodically."""
        if self._sweeper is not None:
            return
        with self.context.sessions() as session:
            # Only this process runs jobs, so a run still "running" at start is orphaned.
            runs.requeue_stuck_runs(session, running_since_before=utcnow())
            SIMULATIONS.requeue_stuck(session, running_since_before=utcnow())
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
        self._simulations.shutdown(wait=True, cancel_futures=True)

    def wait_idle(self) -> None:
        """Block until every analysis handed over so far has finished."""
        self._executor.submit(lambda: None).result()

    def wait_simulations_idle(self) -> None:
        """Block until every simulation handed over so far has finished (and every analysis
        before it, which may have queued one)."""
        self.wait_idle()
        self._simulations.submit(lambda: None).result()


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
