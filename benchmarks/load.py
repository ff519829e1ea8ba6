"""Load benchmark: the real server and workers under clinicians uploading and readers browsing.

    .venv/bin/python -m benchmarks.load [--clinicians 20] [--uploads-each 3] [--readers 50]
                                        [--read-seconds 60] [--think-s 1.0]
                                        [--alone-requests 20] [--alone-uploads 3]

On loopback only, a scratch PostgreSQL database is migrated and seeded
(benchmarks/seed_service.py: 1,000 patients, 10,000 visits, 20,000 runs), then
started as production starts it, outside the embedded mode:

* ``chamberlab serve --workers 2`` (uvicorn with two worker processes, access
  log on), ``CHAMBERLAB_ENV=development``, so that uploads go to Celery through
  Redis (a private db number, a queue prefix of this run only);
* two ``chamberlab worker --concurrency 1`` processes (the sweeper in one).

Then, at once: every clinician uploads a 15-minute 100 Hz recording to a
visit of its own, polls the run as the upload page does (every 0.8 s) until
it ends, and does so ``--uploads-each`` times in sequence; every reader fetches
the patient list, a patient's page (with its trend charts) or a trend, waiting
``--think-s`` between requests, for at least ``--read-seconds`` and until the
uploads are done. Every call carries a bearer token (cookies are Secure on
plain http outside the embedded mode). Afterwards the database is asked
whether every accepted upload got exactly one run and it succeeded.

Before the load, on the same server: one user alone fetches each page
``--alone-requests`` times in turn and uploads ``--alone-uploads`` recordings one
after another; each route's p50 and its server CPU per request are measured there.

Targets, as ratios of the same run (absolute ones do not carry between machines):
each page's p95 under the full load, and while the uploads arrive, at most 3 × its
p50 for a user alone; an upload's answer (p95) at most 3 × its answer alone. The
absolute targets are printed too (no errors; p95 < 300 ms for each page and trend
read; every upload analysed within 60 s of its acceptance), beside the time
``pandas.read_csv`` takes for the benchmark file here, to place this machine
against others. The load generator runs in this process on the same cores as the
server and workers, so the figures include its share of the CPU. The exit code is
0 for any completed run.
"""

from __future__ import annotations

import argparse
import io
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pandas as pd
import redis
from sqlalchemy import func, select

from app.analysis.models import AnalysisRun
from app.core.db import dispose_engines, session_factory
from app.core.migrate import upgrade_database
from app.demo.seed import synthetic_csv
from app.identity.roles import Role
from app.jobs.models import RunStatus
from app.main import API_PREFIX
from app.recordings.models import Recording
from benchmarks.pages import seeded_clinic
from benchmarks.seed_service import SeedSize, seed
from benchmarks.service import FIFTEEN_MINUTES, percentile
from tests.service.accounts import TEST_PASSWORD, add_user
from tests.service.worker_process import WorkerProcess
from tests.support.keys import TEST_AUDIT_KEY, TEST_SECRET_KEY
from tests.support.services import (
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    ensure_redis,
    free_port,
    redis_url,
)

REDIS_DB = 5
SERVER_WORKERS = 2
CELERY_WORKERS = 2
POLL_S = 0.8  # the upload page's polling interval (frontend/static/js/progress.js)
STARTUP_TIMEOUT_S = 90.0
REQUEST_TIMEOUT_S = 120.0
# No upload or read phase may outlast this, whatever the server does.
PHASE_LIMIT_S = 900.0
TARGET_READ_P95_MS = 300.0
TARGET_ANALYSED_S = 60.0
UPLOAD_FORM = {"re_mm": "90", "r0_mm": "60", "limb": "left", "affected": "true"}
UPLOAD_KIND = "POST /api/v1/visits/{id}/recordings"
POLL_KIND = "GET /api/v1/analysis-runs/{id}"
PAGE_SIZE = 50
# Under load a route may take this many times its single-user p50 (p95 against p50).
TARGET_RATIO = 3.0


@dataclass(frozen=True)
class Read:
    """One kind of read, and how a reader picks its URL."""

    kind: str
    url: Callable[[list[int], random.Random], str]


READS: tuple[Read, ...] = (
    Read(
        "GET /patients",
        lambda ids, rng: f"/patients?page={rng.randrange(1, len(ids) // PAGE_SIZE + 1)}",
    ),
    Read("GET /patients/{id}", lambda ids, rng: f"/patients/{rng.choice(ids)}"),
    Read(
        "GET /api/v1/patients/{id}/trend",
        lambda ids, rng: f"{API_PREFIX}/patients/{rng.choice(ids)}/trend",
    ),
)


@dataclass
class Tally:
    """Every request's kind and latency, and every failure; shared by the client threads."""

    latencies_ms: dict[str, list[float]] = field(default_factory=dict)
    # Per kind, when each request ended, to tell the upload phase from the rest.
    ended_at: dict[str, list[float]] = field(default_factory=dict)
    errors: Counter[str] = field(default_factory=Counter)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def record(self, kind: str, latency_ms: float, error: str | None) -> None:
        with self.lock:
            self.latencies_ms.setdefault(kind, []).append(latency_ms)
            self.ended_at.setdefault(kind, []).append(time.perf_counter())
            if error is not None:
                self.errors[f"{kind}: {error}"] += 1

    def error_count(self) -> int:
        return sum(self.errors.values())


@dataclass(frozen=True)
class UploadOutcome:
    run_id: int
    status: str
    accepted_to_end_s: float


def timed(
    client: httpx.Client, tally: Tally, kind: str, method: str, url: str, **kwargs: object
) -> httpx.Response | None:
    """One request, recorded; any answer from 400 up and any exception counts as an error."""
    start = time.perf_counter()
    try:
        response = client.request(method, url, **kwargs)
    except httpx.HTTPError as error:
        tally.record(kind, (time.perf_counter() - start) * 1000, type(error).__name__)
        return None
    error = None if response.status_code < 400 else f"{response.status_code} {response.text[:120]}"
    tally.record(kind, (time.perf_counter() - start) * 1000, error)
    return response if error is None else None


def follow_run(client: httpx.Client, tally: Tally, run_id: int, deadline: float) -> str:
    """Poll the run as the upload page does until it has ended (or the phase limit is hit)."""
    while time.perf_counter() < deadline:
        time.sleep(POLL_S)
        response = timed(client, tally, POLL_KIND, "GET", f"{API_PREFIX}/analysis-runs/{run_id}")
        if response is not None and response.json()["status"] in {"succeeded", "failed"}:
            return response.json()["status"]
    return "unfinished"


def clinician(
    client: httpx.Client, tally: Tally, visit_ids: list[int], data: bytes, out: list[UploadOutcome]
) -> None:
    """Upload to each visit in turn, waiting for each analysis before the next upload."""
    deadline = time.perf_counter() + PHASE_LIMIT_S
    for visit_id in visit_ids:
        response = timed(
            client,
            tally,
            UPLOAD_KIND,
            "POST",
            f"{API_PREFIX}/visits/{visit_id}/recordings",
            files={"file": (f"visit-{visit_id}.csv", data, "text/csv")},
            data=UPLOAD_FORM,
        )
        if response is None:
            continue
        accepted = time.perf_counter()
        run_id = response.json()["analysis_run_id"]
        status = follow_run(client, tally, run_id, deadline)
        out.append(UploadOutcome(run_id, status, time.perf_counter() - accepted))


def reader(
    client: httpx.Client, tally: Tally, patient_ids: list[int], think_s: float,
    keep_going: Callable[[], bool], rng: random.Random,
) -> None:  # fmt: skip
    while keep_going():
        read = rng.choice(READS)
        timed(client, tally, read.kind, "GET", read.url(patient_ids, rng))
        time.sleep(think_s)


def warm_up(client: httpx.Client, patient_ids: list[int], rounds: int = 4) -> None:
    """Unmeasured reads first, so each server process has compiled its templates and queries."""
    rng = random.Random(0)
    for _ in range(rounds * SERVER_WORKERS):
        for read in READS:
            client.get(read.url(patient_ids, rng)).raise_for_status()


@dataclass(frozen=True)
class Alone:
    """One route as a single user sees it, one request at a time."""

    kind: str
    count: int
    errors: int
    p50_ms: float
    server_cpu_ms: float  # the server's CPU per request (its processes and file helpers)


def alone_reads(
    client: httpx.Client, patient_ids: list[int], server_cpu_s: Callable[[], float], requests: int
) -> list[Alone]:
    """Each read ``requests`` times in a row, with no one else on the server."""
    rng, out = random.Random(1), []
    for read in READS:
        tally = Tally()
        before = server_cpu_s()
        for _ in range(requests):
            timed(client, tally, read.kind, "GET", read.url(patient_ids, rng))
        spent_ms = 1000 * (server_cpu_s() - before) / requests
        times = tally.latencies_ms[read.kind]
        out.append(
            Alone(read.kind, requests, tally.error_count(), statistics.median(times), spent_ms)
        )
    return out


def alone_uploads(
    client: httpx.Client, visit_ids: list[int], data: bytes, server_cpu_s: Callable[[], float]
) -> list[Alone]:
    """Uploads one after another, each followed to its end, with no one else on the server;
    the server's CPU counted apart for the upload's answer and for the polls."""
    tally, upload_cpu_s, poll_cpu_s = Tally(), 0.0, 0.0
    deadline = time.perf_counter() + PHASE_LIMIT_S
    for visit_id in visit_ids:
        before = server_cpu_s()
        response = timed(
            client, tally, UPLOAD_KIND, "POST", f"{API_PREFIX}/visits/{visit_id}/recordings",
            files={"file": (f"visit-{visit_id}.csv", data, "text/csv")}, data=UPLOAD_FORM,
        )  # fmt: skip
        answered = server_cpu_s()
        upload_cpu_s += answered - before
        if response is not None:
            follow_run(client, tally, response.json()["analysis_run_id"], deadline)
            poll_cpu_s += server_cpu_s() - answered
    uploads, polls = tally.latencies_ms[UPLOAD_KIND], tally.latencies_ms.get(POLL_KIND, [0.0])
    return [
        Alone(UPLOAD_KIND, len(uploads), tally.error_count(), statistics.median(uploads),
              1000 * upload_cpu_s / len(uploads)),
        Alone(POLL_KIND, len(polls), 0, statistics.median(polls), 1000 * poll_cpu_s / len(polls)),
    ]  # fmt: skip


def print_alone(alone: list[Alone]) -> None:
    print("a single user, one request at a time:")
    print(
        f"{'request kind':<38}{'count':>7}{'errors':>7}{'p50 ms':>9}{'server CPU ms/request':>24}"
    )
    for route in alone:
        print(f"{route.kind:<38}{route.count:>7}{route.errors:>7}{route.p50_ms:>9.1f}"
              f"{route.server_cpu_ms:>24.1f}")  # fmt: skip


def read_csv_ms(data: bytes, repeats: int = 5) -> float:
    """The median time pandas.read_csv takes for the benchmark file: this machine's speed,
    to compare with the machine of another run's absolute figures."""
    spent = []
    for _ in range(repeats):
        started = time.perf_counter()
        pd.read_csv(io.BytesIO(data))
        spent.append(time.perf_counter() - started)
    return 1000 * statistics.median(spent)


def log_in(base_url: str, email: str) -> httpx.Client:
    """A client of its own for one user, logged in with a bearer token over the real server."""
    response = httpx.post(
        f"{base_url}{API_PREFIX}/auth/login",
        json={"email": email, "password": TEST_PASSWORD},
        timeout=REQUEST_TIMEOUT_S,
    )
    response.raise_for_status()
    return httpx.Client(
        base_url=base_url,
        headers={"Authorization": f"Bearer {response.json()['token']}"},
        timeout=REQUEST_TIMEOUT_S,
    )


def stop_group(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM to the process and its children, SIGKILL if they outlive 20 s."""
    if process.poll() is not None:
        return
    os.killpg(process.pid, signal.SIGTERM)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def processes_cpu_s(belongs: Callable[[str, list[str]], bool]) -> float:
    """CPU seconds used so far by the live processes ``belongs(name, stat fields)`` picks."""
    total_ticks = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            head, tail = stat.read_text().rsplit(")", 1)
        except (OSError, ValueError):
            continue  # the process ended meanwhile
        fields = tail.split()
        if belongs(head.split("(", 1)[-1], fields):
            total_ticks += int(fields[11]) + int(fields[12])
    return total_ticks / os.sysconf("SC_CLK_TCK")


def group_cpu_s(pgid: int) -> float:
    """CPU seconds used so far by the live processes of a process group."""
    return processes_cpu_s(lambda _name, fields: int(fields[2]) == pgid)


def idle_cpu_s() -> float:
    """Seconds all cores have been idle (or waiting for the disk) since boot."""
    fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    return (int(fields[4]) + int(fields[5])) / os.sysconf("SC_CLK_TCK")


@dataclass(frozen=True)
class CpuMeter:
    """CPU used by the server, the workers, this load generator and PostgreSQL, and the
    machine's idle time, between two instants."""

    server_pgid: int
    worker_pgids: list[int]

    def read(self) -> tuple[float, float, float, float, float]:
        workers = sum(group_cpu_s(pgid) for pgid in self.worker_pgids)
        postgres = processes_cpu_s(lambda name, _fields: name == "postgres")
        return (
            group_cpu_s(self.server_pgid),
            workers,
            time.process_time(),
            postgres,
            idle_cpu_s(),
        )


@contextmanager
def served(env: dict[str, str], log_path: Path) -> Iterator[tuple[str, int]]:
    """``chamberlab serve --workers`` (uvicorn with several worker processes) on a loopback
    port, as production runs it; yields its URL and process group."""
    port = free_port()
    command = [
        sys.executable, "-m", "app.cli", "serve",
        "--host", "127.0.0.1", "--port", str(port), "--workers", str(SERVER_WORKERS),
    ]  # fmt: skip
    with log_path.open("ab") as log:
        process = subprocess.Popen(
            command, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        # Each worker process logs this line once it can answer.
        while log_path.read_bytes().count(b"Application startup complete") < SERVER_WORKERS:
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"uvicorn did not start:\n{log_path.read_text()}")
            time.sleep(0.2)
        yield f"http://127.0.0.1:{port}", process.pid
    finally:
        stop_group(process)


class CeleryWorker(WorkerProcess):
    """``chamberlab worker --concurrency 1``; the sweeper's schedule file is one per data dir,
    so only one worker of a deployment runs it."""

    def __init__(self, env: dict[str, str], log_path: Path, *, sweeper: bool) -> None:
        self.log_path = log_path
        self.log = open(log_path, "ab")  # noqa: SIM115 (closed in stop)
        command = [sys.executable, "-m", "app.cli", "worker", "--concurrency=1", "--loglevel=INFO"]
        self.process = subprocess.Popen(
            command + ([] if sweeper else ["--no-sweeper"]),
            env=env,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self._wait_ready()


@contextmanager
def celery_workers(env: dict[str, str], log_dir: Path) -> Iterator[list[int]]:
    """The worker processes, each in a process group of its own; yields the groups."""
    workers: list[CeleryWorker] = []
    try:
        for n in range(CELERY_WORKERS):  # one by one, so that a failed start stops the others
            workers.append(CeleryWorker(env, log_dir / f"worker-{n}.log", sweeper=n == 0))  # noqa: PERF401
        yield [worker.process.pid for worker in workers]
    finally:
        for worker in workers:
            worker.stop()


def q(values: list[float], p: int) -> float:
    return percentile(values, p) if len(values) > 1 else values[0]


def print_latencies(tally: Tally, seconds: float) -> int:
    print(f"{'request kind':<38}{'count':>7}{'errors':>7}{'req/s':>8}"
          f"{'p50 ms':>9}{'p95 ms':>9}{'p99 ms':>9}")  # fmt: skip
    errors_by_kind = Counter(key.split(": ", 1)[0] for key in tally.errors.elements())
    for kind, times in sorted(tally.latencies_ms.items()):
        rate = len(times) / seconds
        p50, p95, p99 = statistics.median(times), q(times, 95), q(times, 99)
        print(f"{kind:<38}{len(times):>7}{errors_by_kind[kind]:>7}{rate:>8.1f}"
              f"{p50:>9.1f}{p95:>9.1f}{p99:>9.1f}")  # fmt: skip
    total = sum(len(times) for times in tally.latencies_ms.values())
    print(f"all requests: {total} in {seconds:.1f} s = {total / seconds:.1f} requests/s")
    return total


def by_phase(tally: Tally, kind: str, uploads_ended: float) -> tuple[list[float], list[float]]:
    """A kind's latencies of the requests that ended while uploads ran, and after."""
    times, ended = tally.latencies_ms.get(kind, []), tally.ended_at.get(kind, [])
    during = [t for t, at in zip(times, ended, strict=True) if at <= uploads_ended]
    after = [t for t, at in zip(times, ended, strict=True) if at > uploads_ended]
    return during, after


def print_phases(tally: Tally, uploads_ended: float) -> None:
    """The reads' p95 while uploads were being parsed and analysed, and after."""
    for read in READS:
        during, after = by_phase(tally, read.kind, uploads_ended)
        p95_during = q(during, 95) if during else float("nan")
        p95_after = q(after, 95) if after else float("nan")
        print(f"{read.kind:<38} p95 while uploading {p95_during:7.0f} ms ({len(during)}), "
              f"after {p95_after:7.0f} ms ({len(after)})")  # fmt: skip


@dataclass(frozen=True)
class LedgerCheck:
    """What the database holds for the uploads the server accepted."""

    accepted: int
    stored: int
    with_one_run: int
    succeeded: int
    left_pending: int
    server_times_s: list[float]


def check_ledger(database_url: str, run_ids: list[int], uploader_ids: list[int]) -> LedgerCheck:
    """Every accepted upload: one recording, one run, succeeded; nothing queued or running."""
    with session_factory(database_url)() as session:
        recording_ids = list(
            session.scalars(select(Recording.id).where(Recording.uploaded_by_id.in_(uploader_ids)))
        )
        runs_per_recording = dict(
            session.execute(
                select(AnalysisRun.recording_id, func.count())
                .where(AnalysisRun.recording_id.in_(recording_ids))
                .group_by(AnalysisRun.recording_id)
            ).all()
        )
        accepted = list(session.scalars(select(AnalysisRun).where(AnalysisRun.id.in_(run_ids))))
        pending = session.scalar(
            select(func.count()).where(
                AnalysisRun.status.in_([RunStatus.QUEUED.value, RunStatus.RUNNING.value])
            )
        )
    return LedgerCheck(
        accepted=len(run_ids),
        stored=len(recording_ids),
        with_one_run=sum(1 for run in accepted if runs_per_recording.get(run.recording_id) == 1),
        succeeded=sum(1 for run in accepted if run.status == RunStatus.SUCCEEDED.value),
        left_pending=pending or 0,
        server_times_s=[
            (run.finished_at - run.created_at).total_seconds()
            for run in accepted
            if run.finished_at is not None
        ],
    )


def print_cpu(cpu: list[float], seconds: float, phase: str = "") -> None:
    server, workers, generator, postgres, idle = cpu
    available = seconds * (os.cpu_count() or 1)
    other = available - server - workers - generator - postgres - idle
    print()
    print(f"CPU over the {seconds:.1f} s{' ' + phase if phase else ''}, of {available:.1f} "
          f"core-seconds: server {server:.1f} s, workers {workers:.1f} s, load generator "
          f"{generator:.1f} s, PostgreSQL {postgres:.1f} s, anything else {max(other, 0):.1f} s "
          f"(Redis, the kernel), idle {idle:.1f} s")  # fmt: skip


def verdict(name: str, met: bool, detail: str) -> bool:
    print(f"{name:<66} {detail:<34} {'meets' if met else 'misses'}")
    return met


def ratio_verdicts(tally: Tally, alone: dict[str, Alone], uploads_ended: float) -> list[bool]:
    """Each page's p95 under the full load and while uploads arrive, and the upload's answer,
    against the same route for a user alone in this run."""
    met = []
    for read in READS:
        alone_ms = alone[read.kind].p50_ms
        during, _ = by_phase(tally, read.kind, uploads_ended)
        for phase, times in (("full load", tally.latencies_ms.get(read.kind, [])),
                             ("upload phase", during)):  # fmt: skip
            p95 = q(times, 95) if times else float("inf")
            met.append(verdict(
                f"{read.kind} p95, {phase} ≤ 3 × alone p50", p95 <= TARGET_RATIO * alone_ms,
                f"{p95:.0f} ms = {p95 / alone_ms:.1f} × {alone_ms:.0f} ms",
            ))  # fmt: skip
    uploads, alone_ms = tally.latencies_ms.get(UPLOAD_KIND, []), alone[UPLOAD_KIND].p50_ms
    p95 = q(uploads, 95) if uploads else float("inf")
    met.append(verdict(
        "upload answer p95, under load ≤ 3 × alone", p95 <= TARGET_RATIO * alone_ms,
        f"{p95:.0f} ms = {p95 / alone_ms:.1f} × {alone_ms:.0f} ms",
    ))  # fmt: skip
    return met


def report(
    tally: Tally, seconds: float, outcomes: list[UploadOutcome], ledger: LedgerCheck,
    upload_seconds: float, uploads_ended: float, alone: dict[str, Alone], csv_ms: float,
    server_cpu_s: float,
) -> None:  # fmt: skip
    print()
    total = print_latencies(tally, seconds)
    print(f"server CPU per request under the full load, all routes together: "
          f"{1000 * server_cpu_s / max(total, 1):.1f} ms")  # fmt: skip
    print_phases(tally, uploads_ended)
    succeeded = [o for o in outcomes if o.status == "succeeded"]
    print(f"uploads: {ledger.accepted} accepted, {len(succeeded)} seen succeeded by their "
          f"clinician in {upload_seconds:.1f} s = {60 * len(succeeded) / upload_seconds:.1f} "
          "uploads/min")  # fmt: skip
    times = [o.accepted_to_end_s for o in outcomes]
    if times:
        print(f"accepted (202) → seen ended, by the clinician (polling every {POLL_S} s): "
              f"p50 {statistics.median(times):.1f} s, p95 {q(times, 95):.1f} s, "
              f"max {max(times):.1f} s")  # fmt: skip
    if ledger.server_times_s:
        server = ledger.server_times_s
        print(f"run created → finished, in the database: p50 {statistics.median(server):.1f} s, "
              f"p95 {q(server, 95):.1f} s, max {max(server):.1f} s")  # fmt: skip
    print(f"database: {ledger.stored} recordings stored by the clinicians, {ledger.with_one_run} "
          f"of {ledger.accepted} accepted with exactly one run, {ledger.succeeded} succeeded, "
          f"{ledger.left_pending} runs left queued or running")  # fmt: skip
    if tally.errors:
        print("errors:")
        for error, count in tally.errors.most_common(10):
            print(f"  {count:>5} × {error}")
    print()
    print("ratios to a user alone, in this run:")
    ratios = ratio_verdicts(tally, alone, uploads_ended)
    print()
    print(f"absolute targets; here pandas.read_csv of the benchmark file takes {csv_ms:.0f} ms "
          "(23–32 ms where the absolute targets were first met):")  # fmt: skip
    met = [
        verdict("no errors", tally.error_count() == 0, f"{tally.error_count()} errors"),
    ]
    for read in READS:
        p95 = q(tally.latencies_ms.get(read.kind, [float("inf")]), 95)
        met.append(verdict(f"{read.kind} p95 < 300 ms", p95 < TARGET_READ_P95_MS, f"{p95:.0f} ms"))
    slowest = max(times, default=float("inf"))
    all_analysed = (
        ledger.accepted > 0
        and ledger.succeeded == ledger.accepted == len(succeeded)
        and slowest <= TARGET_ANALYSED_S
    )
    met.append(
        verdict(
            "every upload analysed ≤ 60 s after acceptance",
            all_analysed,
            f"{len(succeeded)}/{ledger.accepted}, max {slowest:.1f} s",
        )
    )
    nothing_lost = (
        ledger.stored == ledger.accepted == ledger.with_one_run and ledger.left_pending == 0
    )
    met.append(verdict("nothing lost or left pending", nothing_lost,
                       f"{ledger.with_one_run}/{ledger.accepted} one run"))  # fmt: skip
    for name, verdicts in (("ratio", ratios), ("absolute", met)):
        missed = len(verdicts) - sum(verdicts)
        print(f"verdict, {name} targets: "
              f"{'all met' if not missed else f'{missed} of {len(verdicts)} missed'}")  # fmt: skip


def print_log_problems(log_dir: Path, limit: int = 40) -> None:
    """The server's and workers' warnings and errors, before their scratch directory goes."""
    for log in sorted(log_dir.glob("*.log")):
        lines = [
            line
            for line in log.read_text(errors="replace").splitlines()
            if any(word in line for word in ("ERROR", "WARNING", "Traceback", "Error:", "Child"))
        ]
        if lines:
            print(f"--- {log.name}: {len(lines)} warning or error lines, the last {limit}:")
            print("\n".join(lines[-limit:]))


def service_env(database_url: str, data_dir: str, prefix: str) -> dict[str, str]:
    """The deployment's settings, and none of this shell's own CHAMBERLAB_* ones."""
    return {
        **{k: v for k, v in os.environ.items() if not k.startswith("CHAMBERLAB_")},
        "CHAMBERLAB_ENV": "development",
        "CHAMBERLAB_DATABASE_URL": database_url,
        "CHAMBERLAB_REDIS_URL": redis_url(REDIS_DB),
        "CHAMBERLAB_DATA_DIR": data_dir,
        "CHAMBERLAB_QUEUE_PREFIX": prefix,
        "CHAMBERLAB_SEED_DEMO": "false",
        "CHAMBERLAB_SECRET_KEY": TEST_SECRET_KEY,
        "CHAMBERLAB_AUDIT_KEY": TEST_AUDIT_KEY,
    }


def run(database_url: str, args: argparse.Namespace) -> None:
    start = time.perf_counter()
    seeded = seed(database_url, SeedSize())
    print(f"seeded {len(seeded.patient_ids)} patients, {seeded.runs} runs "
          f"in {time.perf_counter() - start:.1f} s")  # fmt: skip
    clinic = seeded_clinic(database_url, seeded.patient_ids)
    # Every upload to a visit of its own, each visit of a different patient.
    picked = random.Random(3).sample(
        clinic.visit_ids, args.clinicians * args.uploads_each + args.alone_uploads
    )
    visits, alone_visits = picked[args.alone_uploads :], picked[: args.alone_uploads]
    clinicians = [
        add_user(database_url, (Role.CLINICIAN,), label=f"load-clinician-{n}")
        for n in range(args.clinicians)
    ]
    readers = [
        add_user(database_url, (Role.CLINICIAN,), label=f"load-reader-{n}")
        for n in range(args.readers)
    ]
    alone_user = add_user(database_url, (Role.CLINICIAN,), label="load-alone")
    data = synthetic_csv(FIFTEEN_MINUTES)
    csv_ms = read_csv_ms(data)
    with tempfile.TemporaryDirectory() as data_dir:
        env = service_env(database_url, data_dir, f"load-{uuid.uuid4().hex[:8]}-")
        logs = Path(data_dir)
        with (
            served(env, logs / "server.log") as (base, server_pgid),
            celery_workers(env, logs) as worker_pgids,
        ):
            print(f"uvicorn --workers {SERVER_WORKERS} and {CELERY_WORKERS} × chamberlab worker "
                  f"--concurrency 1 up; {args.clinicians} clinicians × {args.uploads_each} uploads "
                  f"of {len(data) / 1e6:.1f} MB (15 min, 100 Hz), {args.readers} readers "
                  f"(think {args.think_s} s) for ≥ {args.read_seconds} s; the load generator "
                  f"shares the {os.cpu_count()} cores with the server and the workers")  # fmt: skip
            tally, outcomes = Tally(), []
            uploader_clients = [log_in(base, user.email) for user in clinicians]
            reader_clients = [log_in(base, user.email) for user in readers]
            warm_up(reader_clients[0], seeded.patient_ids)
            with log_in(base, alone_user.email) as client:

                def server_cpu_s() -> float:
                    return group_cpu_s(server_pgid)

                alone = alone_reads(client, seeded.patient_ids, server_cpu_s, args.alone_requests)
                alone += alone_uploads(client, alone_visits, data, server_cpu_s)
            print_alone(alone)
            meter = CpuMeter(server_pgid, worker_pgids)
            cpu_before = meter.read()
            began = time.perf_counter()
            uploaders = [
                threading.Thread(
                    target=clinician,
                    args=(client, tally, visits[n :: args.clinicians], data, outcomes),
                )
                for n, client in enumerate(uploader_clients)
            ]
            uploads_done = threading.Event()

            def keep_reading() -> bool:
                elapsed = time.perf_counter() - began
                return elapsed < PHASE_LIMIT_S and (
                    elapsed < args.read_seconds or not uploads_done.is_set()
                )

            browsing = [
                threading.Thread(
                    target=reader,
                    args=(
                        client,
                        tally,
                        seeded.patient_ids,
                        args.think_s,
                        keep_reading,
                        random.Random(n),
                    ),
                )
                for n, client in enumerate(reader_clients)
            ]
            for thread in uploaders + browsing:
                thread.start()
            for thread in uploaders:
                thread.join()
            upload_seconds = time.perf_counter() - began
            cpu_uploading = [
                after - before for after, before in zip(meter.read(), cpu_before, strict=True)
            ]
            uploads_done.set()
            for thread in browsing:
                thread.join()
            seconds = time.perf_counter() - began
            cpu = [after - before for after, before in zip(meter.read(), cpu_before, strict=True)]
            for client in uploader_clients + reader_clients:
                client.close()
        ledger = check_ledger(
            database_url, [o.run_id for o in outcomes], [user.id for user in clinicians]
        )
        print_cpu(cpu, seconds)
        print_cpu(cpu_uploading, upload_seconds, "while uploading")
        report(
            tally, seconds, outcomes, ledger, upload_seconds, began + upload_seconds,
            {route.kind: route for route in alone}, csv_ms, cpu[0],
        )  # fmt: skip
        if tally.errors:
            print_log_problems(logs)


def main() -> None:
    parser = argparse.ArgumentParser(description="chamberlab load benchmark")
    parser.add_argument("--clinicians", type=int, default=20)
    parser.add_argument("--uploads-each", type=int, default=3)
    parser.add_argument("--readers", type=int, default=50)
    parser.add_argument("--read-seconds", type=float, default=60.0)
    parser.add_argument("--think-s", type=float, default=1.0, help="a reader's pause per request")
    parser.add_argument("--alone-requests", type=int, default=20, help="per page, a user alone")
    parser.add_argument("--alone-uploads", type=int, default=3, help="by a user alone")
    args = parser.parse_args()
    for reason in (ensure_postgres(), ensure_redis()):
        if reason is not None:
            sys.exit(f"benchmark needs PostgreSQL and Redis: {reason}")
    database = create_scratch_database("chamberlab_load")
    try:
        upgrade_database(database.url)
        run(database.url, args)
    finally:
        dispose_engines()
        drop_scratch_database(database)
        redis.Redis.from_url(redis_url(REDIS_DB)).flushdb()


if __name__ == "__main__":
    main()
