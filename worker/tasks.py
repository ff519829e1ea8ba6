"""Celery tasks: thin wrappers that carry only ids to the plain job functions."""

from __future__ import annotations

from functools import lru_cache

from app.core.config import get_settings
from app.jobs.dispatcher import CeleryDispatcher
from worker.celery_app import create_celery_app, simulation_time_limits_s
from worker.jobs import INFRASTRUCTURE_ERRORS, analyse_run
from worker.queues import ANALYSIS_TASK, SIMULATION_TASK, SWEEP_TASK
from worker.simulation_jobs import simulate_run

app = create_celery_app(get_settings())

MAX_RETRIES = 8
RETRY_BACKOFF_MAX_S = 300


@lru_cache(maxsize=1)
def _dispatcher() -> CeleryDispatcher:
    return CeleryDispatcher(get_settings())


@app.task(
    name=ANALYSIS_TASK,
    autoretry_for=INFRASTRUCTURE_ERRORS,
    retry_backoff=True,
    retry_backoff_max=RETRY_BACKOFF_MAX_S,
    retry_jitter=True,
    max_retries=MAX_RETRIES,
)
def analyse_run_task(run_id: int) -> str | None:
    status = analyse_run(run_id, _dispatcher().context)
    if status == "succeeded":
        _dispatcher().after_analysis(run_id)
    return status


SIMULATION_SOFT_LIMIT_S, SIMULATION_HARD_LIMIT_S = simulation_time_limits_s()


@app.task(
    name=SIMULATION_TASK,
    autoretry_for=INFRASTRUCTURE_ERRORS,
    retry_backoff=True,
    retry_backoff_max=RETRY_BACKOFF_MAX_S,
    retry_jitter=True,
    max_retries=MAX_RETRIES,
    soft_time_limit=SIMULATION_SOFT_LIMIT_S,
    time_limit=SIMULATION_HARD_LIMIT_S,
)
def simulate_run_task(simulation_id: int) -> str | None:
    return simulate_run(simulation_id, _dispatcher().context)


@app.task(name=SWEEP_TASK)
def sweep_task() -> dict:
    report = _dispatcher().sweep()
    return {
        "requeued": list(report.requeued),
        "dispatched": list(report.dispatched),
        "removed_files": report.removed_files,
    }
