"""Fixtures of the fault scenarios: private servers, a clinic on them, workers and traffic.

Every scenario runs on a PostgreSQL cluster and a Redis of its own (see
``private_services``), so that stopping them disturbs nobody else. Missing
server binaries skip the scenarios with the reason, except under CI.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from app.core.db import dispose_engines
from app.core.migrate import upgrade_database
from tests.reliability.private_services import (
    PrivatePostgres,
    PrivateRedis,
    missing_postgres,
    missing_redis,
)
from tests.reliability.traffic import Traffic
from tests.service.clinic import Clinic
from tests.service.conftest import (
    fast_csv,
    make_account,
    make_client,
    make_clinic,
    make_settings,
    sqlite_clinic,
    sqlite_url,
)
from tests.service.worker_process import WorkerProcess
from tests.support.keys import TEST_SECRET_KEY
from tests.support.services import require

__all__ = [
    "fast_csv",
    "make_account",
    "make_client",
    "make_clinic",
    "make_settings",
    "sqlite_clinic",
    "sqlite_url",
]

JOB_TIME_LIMIT_S = 5
# Short, so that a run orphaned by a killed worker counts as stuck within seconds.
JOB_LEASE_S = 4


@pytest.fixture(scope="session")
def private_postgres() -> Iterator[PrivatePostgres]:
    """A PostgreSQL cluster of these tests alone, which the scenarios may stop and restart."""
    require(missing_postgres(), "private PostgreSQL")
    server = PrivatePostgres()
    try:
        server.start()
        yield server
    finally:
        dispose_engines()
        server.remove()


@pytest.fixture
def reliability_db(private_postgres: PrivatePostgres) -> str:
    """A migrated database of this test's own on the private cluster."""
    if not private_postgres.is_running():  # a failed scenario may have left it stopped
        private_postgres.start()
    url = private_postgres.create_database(f"reliability_{uuid.uuid4().hex[:10]}")
    upgrade_database(url)
    return url


@pytest.fixture
def private_redis(tmp_path: Path) -> Iterator[PrivateRedis]:
    require(missing_redis(), "private Redis")
    server = PrivateRedis(tmp_path / "redis")
    server.start()
    yield server
    server.stop()


# Settings a scenario gives, or leaves at their defaults.
DEFAULTED = (
    "CHAMBERLAB_ENV",
    "CHAMBERLAB_SECRET_KEY",
    "CHAMBERLAB_JOB_TIME_LIMIT_S",
    "CHAMBERLAB_JOB_LEASE_S",
    "CHAMBERLAB_SWEEPER_INTERVAL_S",
)


@pytest.fixture
def job_time_limit_s() -> int:
    """Overridden by a scenario that needs jobs to outlive a longer outage."""
    return JOB_TIME_LIMIT_S


@pytest.fixture
def job_settings(request: pytest.FixtureRequest, job_time_limit_s: int) -> dict[str, str]:
    """The mode and job settings of a scenario: short ones, so that faults are found within
    seconds, unless the scenario names its own (``indirect`` parametrisation)."""
    named: dict[str, str] | None = getattr(request, "param", None)
    if named is not None:
        return named
    return {
        "CHAMBERLAB_ENV": "development",
        "CHAMBERLAB_JOB_TIME_LIMIT_S": str(job_time_limit_s),
        "CHAMBERLAB_JOB_LEASE_S": str(JOB_LEASE_S),
        "CHAMBERLAB_SWEEPER_INTERVAL_S": "1",
    }


@pytest.fixture
def service_env(
    reliability_db: str,
    private_redis: PrivateRedis,
    job_settings: dict[str, str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> dict[str, str]:
    """The settings that the test's API and its worker processes share."""
    prefix = f"rel-{uuid.uuid4().hex[:8]}-"
    monkeypatch.setenv("CHAMBERLAB_QUEUE_PREFIX", prefix)
    if "CHAMBERLAB_SECRET_KEY" in job_settings:  # the accounts' tokens are signed with it
        monkeypatch.setenv("CHAMBERLAB_SECRET_KEY", job_settings["CHAMBERLAB_SECRET_KEY"])
    inherited = {k: v for k, v in os.environ.items() if k not in DEFAULTED}
    return {
        **inherited,
        "CHAMBERLAB_DATABASE_URL": reliability_db,
        "CHAMBERLAB_REDIS_URL": private_redis.url(),
        "CHAMBERLAB_DATA_DIR": str(tmp_path / "data"),
        "CHAMBERLAB_QUEUE_PREFIX": prefix,
        # A shared database refuses the embedded secret; a scenario may name its own.
        "CHAMBERLAB_SECRET_KEY": TEST_SECRET_KEY,
        **job_settings,
    }


@pytest.fixture
def start_worker(
    service_env: dict[str, str], tmp_path: Path
) -> Iterator[Callable[[], WorkerProcess]]:
    """Start ``chamberlab worker`` processes (with the sweeper); all are stopped at the end."""
    started: list[WorkerProcess] = []

    def start() -> WorkerProcess:
        worker = WorkerProcess(service_env, tmp_path / f"worker-{len(started)}.log")
        started.append(worker)
        return worker

    yield start
    for worker in started:
        worker.stop()


@pytest.fixture
def clinic(
    service_env: dict[str, str], make_clinic: Callable[..., Clinic], job_settings: dict[str, str]
) -> Clinic:
    """The API on the private servers, with accounts, a patient and a visit, in the
    scenario's mode and job settings."""
    given = {
        name.removeprefix("CHAMBERLAB_").lower(): value for name, value in job_settings.items()
    }
    return make_clinic(
        service_env["CHAMBERLAB_DATABASE_URL"],
        redis_url=service_env["CHAMBERLAB_REDIS_URL"],
        data_dir=Path(service_env["CHAMBERLAB_DATA_DIR"]),
        **given,
    )


@pytest.fixture
def traffic(clinic: Clinic) -> Iterator[Traffic]:
    """Uploads of distinct recordings in the background while a fault happens."""
    load = Traffic(clinic)
    yield load
    load.stop()
