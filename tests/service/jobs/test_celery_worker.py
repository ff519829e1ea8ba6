"""The production path: PostgreSQL, Redis and a real ``chamberlab worker`` process.

The crash test makes the interruption deterministic with row locks: the
test holds the run's row while the worker claims it, takes the lock again
right after the claim commits, so that the worker's next write (progress
or result) waits; the worker is then killed outright, mid-job.
"""

from __future__ import annotations

import os
import signal
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import psycopg
import pytest

from tests.service.clinic import Clinic
from tests.service.uploads.test_upload_embedded import expected_result
from tests.service.worker_process import WorkerProcess
from tests.support.leftovers import descendants, still_alive
from tests.support.services import ensure_redis, redis_url, require
from worker.commands import WORKER_NICENESS

pytestmark = pytest.mark.integration

REDIS_DB = 2
LOCK_TIMEOUT_S = 60.0
JOB_TIME_LIMIT_S = 4
JOB_LEASE_S = 4  # short, so that a killed job counts as stuck within seconds


@pytest.fixture
def queue_env(postgres_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """Settings shared by this test's API and workers: own queue names, own Redis DB."""
    require(ensure_redis(), "Redis")
    prefix = f"test-{uuid.uuid4().hex[:8]}-"
    monkeypatch.setenv("CHAMBERLAB_QUEUE_PREFIX", prefix)
    env = {
        **os.environ,
        "CHAMBERLAB_ENV": "development",
        "CHAMBERLAB_DATABASE_URL": postgres_url,
        "CHAMBERLAB_REDIS_URL": redis_url(REDIS_DB),
        "CHAMBERLAB_DATA_DIR": str(tmp_path / "data"),
        "CHAMBERLAB_QUEUE_PREFIX": prefix,
        "CHAMBERLAB_JOB_TIME_LIMIT_S": str(JOB_TIME_LIMIT_S),
        "CHAMBERLAB_JOB_LEASE_S": str(JOB_LEASE_S),
        "CHAMBERLAB_SWEEPER_INTERVAL_S": "1",
    }
    return env


@pytest.fixture
def start_worker(
    queue_env: dict[str, str], tmp_path: Path
) -> Iterator[Callable[[], WorkerProcess]]:
    started: list[WorkerProcess] = []

    def start() -> WorkerProcess:
        worker = WorkerProcess(queue_env, tmp_path / f"worker-{len(started)}.log")
        started.append(worker)
        return worker

    yield start
    for worker in started:
        worker.stop()


@pytest.fixture
def pg_clinic(postgres_url: str, queue_env: dict[str, str], make_clinic, tmp_path: Path) -> Clinic:
    return make_clinic(
        postgres_url,
        env="development",
        redis_url=queue_env["CHAMBERLAB_REDIS_URL"],
        data_dir=tmp_path / "data",
        job_time_limit_s=JOB_TIME_LIMIT_S,
    )


def libpq_url(sqlalchemy_url: str) -> str:
    return sqlalchemy_url.replace("postgresql+psycopg://", "postgresql://")


def test_upload_is_analysed_by_the_worker(pg_clinic: Clinic, start_worker, fast_csv: bytes):
    start_worker()
    response = pg_clinic.upload(fast_csv)
    assert response.status_code == 202, response.text

    run = pg_clinic.wait_for_run(response.json()["analysis_run_id"])

    assert run["status"] == "succeeded", run["error"]
    assert run["attempts"] == 1
    assert run["result"] == expected_result(fast_csv)


def niceness_of_group(pgid: int) -> dict[int, int]:
    """The nice value of each live process of a process group, by pid (from /proc)."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == pgid:
            found[int(stat.parent.name)] = int(fields[16])
    return found


def test_the_worker_runs_below_the_web_server(start_worker) -> None:
    """The worker and its pool's processes yield the processor to the pages being served."""
    worker = start_worker()
    niceness = niceness_of_group(worker.process.pid)
    assert len(niceness) >= 2  # the worker and at least one pool process
    assert set(niceness.values()) == {os.nice(0) + WORKER_NICENESS}


def test_no_pool_process_outlives_its_worker_killed_outright(start_worker) -> None:
    """Only the worker's main process is killed (as the out-of-memory killer would): its
    pool's processes and its embedded schedule end with it instead of living on."""
    worker = start_worker()
    children = descendants(worker.process.pid)
    assert len(children) >= 2, children  # a pool process and the embedded schedule
    os.kill(worker.process.pid, signal.SIGKILL)
    worker.process.wait()
    left = still_alive(children)
    for pid in left:
        os.kill(pid, signal.SIGKILL)  # ours: ended here rather than at the run's end
    assert left == []


def wait_for_lock_waiter(conn: psycopg.Connection, database: str, count: int = 1) -> None:
    """Until ``count`` other backends of ``database`` wait for a lock."""
    deadline = time.monotonic() + LOCK_TIMEOUT_S
    while time.monotonic() < deadline:
        waiting = conn.execute(
            "SELECT count(*) FROM pg_stat_activity WHERE datname = %s "
            "AND wait_event_type = 'Lock' AND pid <> pg_backend_pid()",
            (database,),
        ).fetchone()[0]
        if waiting >= count:
            return
        time.sleep(0.05)
    raise AssertionError("no backend came to wait for the lock")


@pytest.mark.slow
def test_a_worker_killed_mid_job_leaves_a_run_that_finishes_exactly_once(
    pg_clinic: Clinic, start_worker, fast_csv: bytes, postgres_url: str
):
    response = pg_clinic.upload(fast_csv)  # queued; no worker is running yet
    assert response.status_code == 202, response.text
    run_id = response.json()["analysis_run_id"]
    url, database = libpq_url(postgres_url), postgres_url.rsplit("/", 1)[1]
    lock_sql = "SELECT status, attempts FROM analysis_run WHERE id = %s FOR UPDATE"

    with (
        psycopg.connect(url) as first,
        psycopg.connect(url) as second,
        psycopg.connect(url, autocommit=True) as observer,
    ):
        first.execute(lock_sql, (run_id,))
        worker = start_worker()
        wait_for_lock_waiter(observer, database)  # the worker's claim waits for `first`
        taken: list[tuple] = []
        relock = threading.Thread(
            target=lambda: taken.append(second.execute(lock_sql, (run_id,)).fetchone())
        )
        relock.start()
        wait_for_lock_waiter(observer, database, count=2)  # `second` queues behind the claim
        first.rollback()
        relock.join(timeout=LOCK_TIMEOUT_S)
        assert taken == [("running", 1)]  # claimed, and the worker's next write now waits
        wait_for_lock_waiter(observer, database)
        worker.kill()
        second.rollback()

    assert pg_clinic.run(run_id)["status"] == "running"  # as a crash leaves it
    start_worker()  # its sweeper finds the run's lease expired and requeues it

    run = pg_clinic.wait_for_run(run_id, timeout_s=60)
    assert run["status"] == "succeeded", run["error"]
    assert run["attempts"] == 2
    assert run["result"] == expected_result(fast_csv)
