"""The Celery tasks: one per job kind, and the sweep; each carries only an id."""

from __future__ import annotations

import os
from functools import lru_cache

from celery import Celery
from celery.signals import beat_embedded_init, worker_process_init

from app.core.config import get_settings
from app.core.lifetime import die_with_parent
from app.job_kinds import JOB_KINDS
from app.jobs.celery_config import SWEEP_TASK, create_celery_app
from app.jobs.dispatcher import CeleryDispatcher
from app.jobs.kind import JobKind
from app.jobs.runner import INFRASTRUCTURE_ERRORS

MAX_RETRIES = 8
RETRY_BACKOFF_MAX_S = 300

app = create_celery_app(get_settings(), JOB_KINDS)


@lru_cache(maxsize=1)
def _dispatcher() -> CeleryDispatcher:
    return CeleryDispatcher(get_settings(), JOB_KINDS)


def register(celery: Celery, kind: JobKind) -> None:
    """The task that runs ``kind``'s rows, retried while the infrastructure is down."""
    limits = kind.time_limits(get_settings())

    def run(row_id: int) -> str | None:
        return _dispatcher().execute(kind, row_id)

    celery.task(
        run,
        name=kind.task,
        autoretry_for=INFRASTRUCTURE_ERRORS,
        retry_backoff=True,
        retry_backoff_max=RETRY_BACKOFF_MAX_S,
        retry_jitter=True,
        max_retries=MAX_RETRIES,
        soft_time_limit=limits.soft_s,
        time_limit=limits.hard_s,
    )


for job_kind in JOB_KINDS:
    register(app, job_kind)


@app.task(name=SWEEP_TASK)
def sweep_task() -> dict[str, object]:
    report = _dispatcher().sweep()
    return {
        "kinds": {
            name: {"requeued": list(swept.requeued), "dispatched": list(swept.dispatched)}
            for name, swept in report.kinds.items()
        },
        "removed_files": report.removed_files,
    }


@worker_process_init.connect
def _die_with_the_worker(**_: object) -> None:
    """A pool process ends with the worker that forked it, even one killed outright, so
    that no orphan keeps computing (or holding a queue message) after a crash."""
    die_with_parent(os.getppid())


@beat_embedded_init.connect
def _embedded_beat_dies_with_the_worker(**_: object) -> None:
    """The worker's embedded schedule (``--beat``) is a child process too."""
    die_with_parent(os.getppid())
