"""Service benchmark on PostgreSQL: trend and list latency, upload-to-result time, export rate.

    .venv/bin/python -m benchmarks.service [--database-url URL] [--requests 300]

Without ``--database-url`` a scratch database is created on the local
PostgreSQL, migrated, seeded (benchmarks/seed_service.py: 1,000 patients,
10,000 visits, 20,000 analysis runs) and dropped at the end. The reads go
through the ASGI app in-process (no network), as their target is stated:

* ``GET /patients/{id}/trend`` and a patient list page: p95 < 50 ms;
* upload → run succeeded for a 15-minute 100 Hz recording with a real
  ``chamberlab worker`` on Redis: < 2 s;
* ``GET /exports/cohort.csv``, streamed over loopback HTTP from uvicorn:
  ≥ 20,000 rows/s.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import uvicorn
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.core.db import dispose_engines
from app.core.migrate import upgrade_database
from app.demo.seed import synthetic_csv
from app.identity.roles import Role
from app.main import API_PREFIX, create_app
from benchmarks.seed_service import SeedSize, seed
from estimator.synthetic import DemoParameters
from tests.service.accounts import add_user, log_in
from tests.service.worker_process import WorkerProcess
from tests.support.keys import install_test_keys
from tests.support.services import (
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    ensure_redis,
    free_port,
    redis_url,
)

install_test_keys()  # a database other than the embedded SQLite needs its own keys

REDIS_DB = 2
# 150 s lead + three 250-s cycles (50, 80, 100 mmHg held 180 s) = 15 minutes.
FIFTEEN_MINUTES = DemoParameters(lead_s=150.0, sampling_hz=100.0)


def percentile(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def latencies_ms(call: Callable[[], None], requests: int, warmup: int = 20) -> list[float]:
    for _ in range(warmup):
        call()
    times = []
    for _ in range(requests):
        start = time.perf_counter()
        call()
        times.append((time.perf_counter() - start) * 1000)
    return times


def report_latency(name: str, times: list[float]) -> None:
    p50, p95 = statistics.median(times), percentile(times, 95)
    verdict = "meets" if p95 < 50 else "misses"
    print(f"{name:<28} p50 {p50:7.2f} ms   p95 {p95:7.2f} ms   ({verdict} p95 < 50 ms)")


def checked_get(client: TestClient, path: str, headers: dict[str, str]) -> None:
    response = client.get(path, headers=headers)
    if response.status_code != 200:
        raise RuntimeError(f"GET {path}: {response.status_code} {response.text[:200]}")


def bench_reads(client: TestClient, headers: dict, patient_ids: list[int], requests: int) -> None:
    rng = random.Random(1)
    trend = latencies_ms(
        lambda: checked_get(
            client, f"{API_PREFIX}/patients/{rng.choice(patient_ids)}/trend", headers
        ),
        requests,
    )
    report_latency("GET /patients/{id}/trend", trend)
    pages = len(patient_ids) // 50
    listing = latencies_ms(
        lambda: checked_get(
            client, f"{API_PREFIX}/patients?limit=50&offset={50 * rng.randrange(pages)}", headers
        ),
        requests,
    )
    report_latency("GET /patients (50 per page)", listing)


@contextmanager
def served(app: FastAPI) -> Iterator[str]:
    """The app on a loopback port (uvicorn in a thread); yields its base URL."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join()


def bench_export(app: FastAPI, headers: dict) -> None:
    """Streamed over real HTTP: the in-process test client would measure its own buffering."""
    with served(app) as base:
        for attempt in (1, 2, 3):
            start = time.perf_counter()
            rows = 0
            url = f"{base}{API_PREFIX}/exports/cohort.csv"
            with httpx.stream("GET", url, headers=headers, timeout=120) as response:
                if response.status_code != 200:
                    raise RuntimeError(f"export: {response.status_code}")
                for chunk in response.iter_bytes():
                    rows += chunk.count(b"\n")
            elapsed = time.perf_counter() - start
            rate = (rows - 1) / elapsed
            verdict = "meets" if rate >= 20_000 else "misses"
            print(
                f"cohort.csv export (run {attempt})   {rows - 1} rows in {elapsed:5.2f} s = "
                f"{rate:,.0f} rows/s   ({verdict} ≥ 20,000 rows/s)"
            )


def bench_upload(client: TestClient, headers: dict, visit_id: int, repeats: int) -> None:
    data = synthetic_csv(FIFTEEN_MINUTES)
    form = {"re_mm": "90", "r0_mm": "60", "limb": "left", "affected": "true"}
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        response = client.post(
            f"{API_PREFIX}/visits/{visit_id}/recordings",
            files={"file": ("fifteen-minutes.csv", data, "text/csv")},
            data=form,
            headers=headers,
        )
        run_id = response.json()["analysis_run_id"]
        while True:
            run = client.get(f"{API_PREFIX}/analysis-runs/{run_id}", headers=headers).json()
            if run["status"] in {"succeeded", "failed"}:
                break
            time.sleep(0.01)
        times.append(time.perf_counter() - start)
        if run["status"] != "succeeded":
            raise RuntimeError(f"run {run_id} failed: {run['error']}")
    median = statistics.median(times)
    verdict = "meets" if median < 2 else "misses"
    print(
        f"upload → succeeded, 15 min at 100 Hz ({len(data) / 1e6:.1f} MB): median {median:.2f} s, "
        f"max {max(times):.2f} s over {repeats}   ({verdict} < 2 s)"
    )


def run(database_url: str, requests: int, upload_repeats: int) -> None:
    with tempfile.TemporaryDirectory() as data_dir:
        prefix = f"bench-{uuid.uuid4().hex[:8]}-"
        os.environ["CHAMBERLAB_QUEUE_PREFIX"] = prefix
        settings = Settings(
            env="development",
            database_url=database_url,
            redis_url=redis_url(REDIS_DB),
            data_dir=Path(data_dir),
            seed_demo=False,
        )
        start = time.perf_counter()
        seeded = seed(database_url, SeedSize())
        print(f"seeded {len(seeded.patient_ids)} patients, {seeded.runs} runs "
              f"in {time.perf_counter() - start:.1f} s")  # fmt: skip
        clinician = add_user(database_url, (Role.CLINICIAN,), label="bench-clinician")
        admin = add_user(database_url, (Role.ADMIN,), label="bench-admin")
        client = TestClient(create_app(settings))
        clinical = {"Authorization": f"Bearer {log_in(client, clinician.email)}"}
        admin_headers = {"Authorization": f"Bearer {log_in(client, admin.email)}"}

        bench_reads(client, clinical, seeded.patient_ids, requests)
        bench_export(client.app, admin_headers)

        env = {
            **os.environ,
            "CHAMBERLAB_ENV": "development",
            "CHAMBERLAB_DATABASE_URL": database_url,
            "CHAMBERLAB_REDIS_URL": settings.redis_url,
            "CHAMBERLAB_DATA_DIR": data_dir,
        }
        visit = client.get(
            f"{API_PREFIX}/patients/{seeded.patient_ids[0]}/visits", headers=clinical
        ).json()["items"][0]
        worker = WorkerProcess(env, Path(data_dir) / "worker.log")
        try:
            bench_upload(client, clinical, visit["id"], upload_repeats)
        finally:
            worker.stop()
        client.close()


def main() -> None:
    parser = argparse.ArgumentParser(description="chamberlab service benchmark")
    parser.add_argument("--database-url", help="a migrated, empty PostgreSQL database")
    parser.add_argument("--requests", type=int, default=300)
    parser.add_argument("--upload-repeats", type=int, default=5)
    args = parser.parse_args()
    for reason in (ensure_postgres(), ensure_redis()):
        if reason is not None:
            sys.exit(f"benchmark needs PostgreSQL and Redis: {reason}")
    if args.database_url:
        run(args.database_url, args.requests, args.upload_repeats)
        return
    database = create_scratch_database("chamberlab_bench")
    try:
        upgrade_database(database.url)
        run(database.url, args.requests, args.upload_repeats)
    finally:
        dispose_engines()
        drop_scratch_database(database)


if __name__ == "__main__":
    main()
