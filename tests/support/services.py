"""The real PostgreSQL and Redis that the integration tests use.

Where a service is installed but stopped, it is started with the command the
machine documents. Where it is missing, the integration tests are skipped with
that reason, except under CI (``CI=true``), where a missing service fails the
run: CI must never skip them.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
import uuid
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

import pytest

POSTGRES_HOST = os.environ.get("CHAMBERLAB_TEST_PG_HOST", "127.0.0.1")
POSTGRES_PORT = int(os.environ.get("CHAMBERLAB_TEST_PG_PORT", "5432"))
POSTGRES_ADMIN_DB = os.environ.get("CHAMBERLAB_TEST_PG_DB", "test")
REDIS_HOST = os.environ.get("CHAMBERLAB_TEST_REDIS_HOST", "127.0.0.1")
REDIS_PORT = int(os.environ.get("CHAMBERLAB_TEST_REDIS_PORT", "6379"))

START_TIMEOUT_S = 30.0


def running_in_ci() -> bool:
    return os.environ.get("CI", "").lower() in {"1", "true", "yes"}


def free_port() -> int:
    """A loopback port nothing listens on now (the OS picks it)."""
    with closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def port_open(host: str, port: int, timeout_s: float = 0.5) -> bool:
    with closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as sock:
        sock.settimeout(timeout_s)
        return sock.connect_ex((host, port)) == 0


def _wait_for_port(host: str, port: int) -> bool:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if port_open(host, port):
            return True
        time.sleep(0.2)
    return False


def _start_postgres() -> str | None:
    """Start the installed cluster; return None on success or the reason it failed."""
    if shutil.which("pg_ctlcluster") is None or not Path("/etc/postgresql").is_dir():
        return "PostgreSQL is not installed (no pg_ctlcluster)"
    versions = sorted(p.name for p in Path("/etc/postgresql").iterdir())
    if not versions:
        return "PostgreSQL is installed but has no cluster under /etc/postgresql"
    command = ["pg_ctlcluster", "--skip-systemctl-redirect", versions[-1], "main", "start"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0 and not port_open(POSTGRES_HOST, POSTGRES_PORT):
        return f"could not start PostgreSQL: {result.stderr.strip() or result.stdout.strip()}"
    return None if _wait_for_port(POSTGRES_HOST, POSTGRES_PORT) else "PostgreSQL did not start"


def _start_redis() -> str | None:
    if shutil.which("redis-server") is None:
        return "Redis is not installed (no redis-server)"
    Path("/var/lib/redis").mkdir(parents=True, exist_ok=True)
    Path("/var/log/redis").mkdir(parents=True, exist_ok=True)
    command = [
        "redis-server", "--daemonize", "yes", "--bind", "127.0.0.1", "-::1",
        "--port", str(REDIS_PORT), "--save", "", "--appendonly", "no",
        "--dir", "/var/lib/redis", "--logfile", "/var/log/redis/ci.log",
    ]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        return f"could not start Redis: {result.stderr.strip() or result.stdout.strip()}"
    return None if _wait_for_port(REDIS_HOST, REDIS_PORT) else "Redis did not start"


def ensure_postgres() -> str | None:
    """Return None when PostgreSQL answers (starting it if needed), else why not."""
    if port_open(POSTGRES_HOST, POSTGRES_PORT):
        return None
    return _start_postgres()


def ensure_redis() -> str | None:
    if port_open(REDIS_HOST, REDIS_PORT):
        return None
    return _start_redis()


def require(reason: str | None, what: str) -> None:
    """Skip (or, under CI, fail) the calling test when a service is unavailable."""
    if reason is None:
        return
    message = f"{what} unavailable: {reason}"
    if running_in_ci():
        pytest.fail(f"{message}; CI must not skip integration tests", pytrace=False)
    pytest.skip(message)


def postgres_url(database: str, driver: str = "postgresql+psycopg") -> str:
    user = os.environ.get("CHAMBERLAB_TEST_PG_USER", "postgres")
    return f"{driver}://{user}@{POSTGRES_HOST}:{POSTGRES_PORT}/{database}"


def redis_url(db: int = 0) -> str:
    """The test Redis database `db`, shifted by CHAMBERLAB_TEST_REDIS_DB_OFFSET.

    Queues are shared per Redis database, so two test runs on one machine (two
    checkouts, say) would take each other's tasks; each run can be given its own range.
    """
    offset = int(os.environ.get("CHAMBERLAB_TEST_REDIS_DB_OFFSET", "0"))
    return f"redis://{REDIS_HOST}:{REDIS_PORT}/{(db + offset) % 16}"


@dataclass(frozen=True)
class ScratchDatabase:
    """An empty PostgreSQL database of its own, so that concurrent runs never collide."""

    name: str
    url: str


def create_scratch_database(prefix: str = "chamberlab_test") -> ScratchDatabase:
    import psycopg

    name = f"{prefix}_{uuid.uuid4().hex[:12]}"
    admin = postgres_url(POSTGRES_ADMIN_DB, driver="postgresql")
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return ScratchDatabase(name=name, url=postgres_url(name))


def drop_scratch_database(database: ScratchDatabase) -> None:
    import psycopg

    admin = postgres_url(POSTGRES_ADMIN_DB, driver="postgresql")
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{database.name}" WITH (FORCE)')
