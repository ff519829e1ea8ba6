"""A worker killed outright (SIGKILL) mid-job while uploads keep coming, then restarted.

The interruption is made deterministic with row locks (``row_locks``): the
worker is caught right after it claimed the victim run, and its whole process
group is then killed. The run is left "running"
as a crash leaves it; the restarted worker's sweeper must requeue it once its
lease has run out (its heartbeat died with the worker), and every other upload
must be analysed meanwhile. Once with short settings, and once in production mode
with the default ones, where every run must be finished within a minute of the
replacement's start.
"""

from __future__ import annotations

import time

import pytest

from tests.reliability.outcome import assert_every_accepted_upload_analysed_once
from tests.reliability.row_locks import hold_run_after_its_claim
from tests.reliability.traffic import Traffic
from tests.service.clinic import Clinic
from tests.service.jobs.test_celery_worker import libpq_url

pytestmark = pytest.mark.integration

# Production mode, and nothing else set: the default lease, sweep interval and time limit.
PRODUCTION_DEFAULTS = {
    "CHAMBERLAB_ENV": "production",
    "CHAMBERLAB_SECRET_KEY": "a-production-secret-of-the-tests-own-0123456789",
}
RECOVERY_WITH_DEFAULTS_S = 60.0


@pytest.mark.parametrize("job_settings", [PRODUCTION_DEFAULTS], indirect=True)
def test_with_default_settings_a_killed_workers_runs_finish_within_a_minute(
    clinic: Clinic, traffic: Traffic, start_worker, reliability_db: str, tmp_path
):
    assert clinic.settings.env == "production"
    assert clinic.settings.job_time_limit_s >= 10 * RECOVERY_WITH_DEFAULTS_S  # not the cause
    recovered_s = kill_mid_run_and_recover(clinic, traffic, start_worker, reliability_db, tmp_path)
    assert recovered_s <= RECOVERY_WITH_DEFAULTS_S


def test_a_killed_worker_loses_no_upload_and_runs_each_once(
    clinic: Clinic, traffic: Traffic, start_worker, reliability_db: str, tmp_path
):
    kill_mid_run_and_recover(clinic, traffic, start_worker, reliability_db, tmp_path)


def kill_mid_run_and_recover(
    clinic: Clinic, traffic: Traffic, start_worker, reliability_db: str, tmp_path
) -> float:
    """Kill the worker mid-run, start a replacement; seconds from its start until every run
    of the killed worker (and every upload meanwhile) is finished, each exactly once."""
    victim = traffic.upload_one()  # queued before any worker runs
    assert victim.accepted, victim.body
    run_id = victim.body["analysis_run_id"]
    url, database = libpq_url(reliability_db), reliability_db.rsplit("/", 1)[1]

    worker, second = hold_run_after_its_claim(url, database, run_id, start_worker)
    traffic.start()
    traffic.wait_for_uploads(4)  # queued behind the victim, in flight
    worker.kill()
    killed_at = time.monotonic()
    second.rollback()
    second.close()
    assert clinic.run(run_id)["status"] == "running"  # as the crash left it

    replaced_at = time.monotonic()
    start_worker()
    traffic.wait_for_uploads(4)
    traffic.stop()
    victim_run = clinic.wait_for_run(run_id, timeout_s=120)
    recovered_s = time.monotonic() - killed_at

    attempts = traffic.snapshot()
    assert all(attempt.accepted for attempt in attempts), [a.body for a in attempts]
    settled = assert_every_accepted_upload_analysed_once(
        database_url=reliability_db,
        data_dir=clinic.settings.data_dir,
        accepted=attempts,
        worker_logs=sorted(tmp_path.glob("worker-*.log")),
    )
    assert victim_run["attempts"] == 2  # the killed attempt, and the one that finished
    assert all(run.attempts == 1 for rid, run in settled.runs.items() if rid != run_id)
    finished_s = max(run.finished_at for run in settled.runs.values()).timestamp()
    after_replacement_s = finished_s - (time.time() - (time.monotonic() - replaced_at))
    print(
        f"\n[worker killed] uploads={len(attempts)} accepted={len(attempts)} "
        f"victim recovered {recovered_s:.1f} s after the kill; every run finished "
        f"{after_replacement_s:.1f} s after the replacement started; "
        f"max upload latency {max(a.latency_s for a in attempts):.2f} s"
    )
    return after_replacement_s
