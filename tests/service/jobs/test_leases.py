"""Leases: a run whose heartbeat stopped is requeued whatever its time limit, and a slow
run whose heartbeat beats is never requeued."""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from datetime import timedelta

from sqlalchemy import update

from app.analysis import service as runs
from app.analysis.job import ANALYSIS_JOB, estimate_run
from app.analysis.models import AnalysisRun
from app.jobs.dispatcher import app_dispatcher
from app.jobs.heartbeat import BEATS_PER_LEASE
from app.jobs.kind import JobContext, Progress
from app.jobs.runner import run_claimed
from app.jobs.sweeper import sweep_kind
from tests.service.clinic import Clinic

# Far beyond the leases these tests give, as the default job time limit is.
TIME_LIMIT = timedelta(minutes=10)


def requeue_pass(context: JobContext) -> tuple[int, ...]:
    return sweep_kind(
        ANALYSIS_JOB, context.sessions, lambda ids: [],
        stuck_after=TIME_LIMIT, dispatch_grace=TIME_LIMIT,
    ).requeued  # fmt: skip


def queue_again(context: JobContext, run_id: int) -> None:
    with context.sessions() as session:
        session.execute(update(AnalysisRun).where(AnalysisRun.id == run_id).values(status="queued"))
        session.commit()


def test_a_run_whose_lease_expired_is_requeued_within_its_time_limit(
    sqlite_clinic: Clinic, fast_csv: bytes
):
    run_id = sqlite_clinic.upload(fast_csv).json()["analysis_run_id"]
    sqlite_clinic.wait_for_run(run_id)
    context = app_dispatcher(sqlite_clinic.client.app).context
    queue_again(context, run_id)
    with context.sessions() as session:
        dead = runs.LIFECYCLE.claim(session, run_id, lease=timedelta(seconds=1))
    assert dead is not None
    assert requeue_pass(context) == ()  # leased: its worker may be working
    time.sleep(1.2)  # no heartbeat: the worker is gone

    assert requeue_pass(context) == (run_id,)  # started a second ago, far within its limit
    with context.sessions() as session:
        current = runs.LIFECYCLE.claim(session, run_id)
        assert current == dead + 1  # claimable again
        assert not runs.LIFECYCLE.renew_lease(session, run_id, dead, timedelta(seconds=30))
        assert not runs.LIFECYCLE.fail(session, run_id, dead, "late", estimator_version="x")
    assert sqlite_clinic.run(run_id)["status"] == "running"


def test_a_slow_run_with_a_beating_heart_is_never_requeued(sqlite_clinic: Clinic, fast_csv: bytes):
    run_id = sqlite_clinic.upload(fast_csv).json()["analysis_run_id"]
    sqlite_clinic.wait_for_run(run_id)
    base = app_dispatcher(sqlite_clinic.client.app).context
    lease = timedelta(seconds=1)
    context = replace(base, lease=lease)
    slow_s = 4 * lease.total_seconds()

    def slow_compute(row_id: int, ctx: JobContext, progress: Progress) -> dict:
        time.sleep(slow_s)  # no progress reported all along, as in a long solver call
        return estimate_run(row_id, ctx, progress)

    slow_kind = replace(ANALYSIS_JOB, compute=slow_compute)
    queue_again(context, run_id)
    outcome: list[str | None] = []
    job = threading.Thread(target=lambda: outcome.append(run_claimed(slow_kind, run_id, context)))
    job.start()
    requeued: list[int] = []
    while job.is_alive():
        requeued += requeue_pass(context)
        time.sleep(lease.total_seconds() / BEATS_PER_LEASE)
    job.join()

    assert requeued == []
    assert outcome == ["succeeded"]
    run = sqlite_clinic.run(run_id)
    assert (run["status"], run["attempts"]) == ("succeeded", 2)  # the upload's, then this one
