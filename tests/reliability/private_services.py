"""PostgreSQL and Redis servers of the reliability tests' own, on free ports in temp dirs.

The fault scenarios stop and restart their servers; the machine's shared
PostgreSQL and Redis, which other test runs use at the same time, are never
touched. Each server here can be stopped, started again on the same port and
data directory, and is removed at the end.
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from tests.support.services import free_port, port_open

START_TIMEOUT_S = 60.0
PG_BIN_GLOB = "/usr/lib/postgresql/*/bin"


def wait_until(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.1)


def postgres_bin_dir() -> Path | None:
    """The newest installed PostgreSQL server binaries (initdb, pg_ctl), or None."""
    candidates = sorted(glob.glob(PG_BIN_GLOB), key=lambda p: int(Path(p).parent.name))
    for directory in reversed(candidates):
        if (Path(directory) / "initdb").exists() and (Path(directory) / "pg_ctl").exists():
            return Path(directory)
    found = shutil.which("initdb")
    return Path(found).parent if found and shutil.which("pg_ctl") else None


def missing_postgres() -> str | None:
    return None if postgres_bin_dir() else "no PostgreSQL server binaries (initdb, pg_ctl)"


def missing_redis() -> str | None:
    return None if shutil.which("redis-server") else "Redis is not installed (no redis-server)"


class PrivatePostgres:
    """A throw-away PostgreSQL cluster: ``initdb`` once, then start/stop/restart at will.

    As root the server must run as the ``postgres`` OS user, so the directory
    (under /tmp, which that user can reach) is handed to it.
    """

    def __init__(self) -> None:
        self.bin_dir = postgres_bin_dir()
        if self.bin_dir is None:
            raise RuntimeError(missing_postgres())
        self.root = Path(tempfile.mkdtemp(prefix="chamberlab-pg-"))
        self.data_dir = self.root / "data"
        self.port = free_port()
        self._as_postgres = os.geteuid() == 0
        if self._as_postgres:
            shutil.chown(self.root, "postgres", "postgres")
        self._run("initdb", "-D", str(self.data_dir), "-A", "trust", "-U", "postgres", "-N")

    def _run(self, tool: str, *args: str) -> None:
        command = [str(self.bin_dir / tool), *args]
        if self._as_postgres:
            command = ["runuser", "-u", "postgres", "--", *command]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"{tool} failed: {result.stderr.strip() or result.stdout.strip()}")

    def start(self) -> None:
        options = (
            f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 "
            "-c fsync=off -c full_page_writes=off -c max_connections=100"
        )
        self._run(
            "pg_ctl", "-D", str(self.data_dir), "-o", options,
            "-l", str(self.root / "server.log"), "-w", "-t", "60", "start",
        )  # fmt: skip
        wait_until(self.is_running, START_TIMEOUT_S, "the private PostgreSQL")

    def stop(self) -> None:
        """Stop at once, cutting every connection (what clients see of a crash or restart)."""
        self._run("pg_ctl", "-D", str(self.data_dir), "-m", "immediate", "-w", "stop")
        wait_until(lambda: not self.is_running(), START_TIMEOUT_S, "PostgreSQL to stop")

    def restart(self) -> None:
        self.stop()
        self.start()

    def is_running(self) -> bool:
        return port_open("127.0.0.1", self.port)

    def url(self, database: str = "postgres", driver: str = "postgresql+psycopg") -> str:
        return f"{driver}://postgres@127.0.0.1:{self.port}/{database}"

    def create_database(self, name: str) -> str:
        """A new empty database; its SQLAlchemy URL."""
        import psycopg

        with psycopg.connect(self.url(driver="postgresql"), autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def remove(self) -> None:
        if self.is_running():
            self.stop()
        shutil.rmtree(self.root, ignore_errors=True)


class PrivateRedis:
    """A Redis without persistence on a free port: a stop loses every queued message."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.root.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.process: subprocess.Popen | None = None

    def start(self) -> None:
        log = open(self.root / "redis.log", "ab")  # noqa: SIM115 (owned by the child)
        self.process = subprocess.Popen(
            [
                "redis-server", "--port", str(self.port), "--bind", "127.0.0.1",
                "--save", "", "--appendonly", "no", "--dir", str(self.root),
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
        )  # fmt: skip
        log.close()
        wait_until(self.is_running, START_TIMEOUT_S, "the private Redis")

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=30)
        self.process = None
        wait_until(lambda: not self.is_running(), START_TIMEOUT_S, "Redis to stop")

    def pause(self) -> None:
        """Freeze the server (SIGSTOP): connections stay open but nothing answers, as when
        a broker hangs or a network path silently drops packets."""
        assert self.process is not None
        self.process.send_signal(signal.SIGSTOP)

    def resume(self) -> None:
        assert self.process is not None
        self.process.send_signal(signal.SIGCONT)

    def is_running(self) -> bool:
        return port_open("127.0.0.1", self.port)

    def url(self, db: int = 0) -> str:
        return f"redis://127.0.0.1:{self.port}/{db}"
