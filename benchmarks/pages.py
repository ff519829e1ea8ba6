"""Page benchmark on PostgreSQL: server-side render time of the browser pages.

    .venv/bin/python -m benchmarks.pages [--database-url URL] [--requests 200]

Without ``--database-url`` a scratch database is created on the local
PostgreSQL, migrated, seeded (benchmarks/seed_service.py: 1,000 patients,
10,000 visits, 20,000 analysis runs) and dropped at the end. Pages are fetched
through the ASGI app in-process with a logged-in browser session (cookie), so
the times are the server's: routing, queries, audit rows and templates.
Target: p95 < 100 ms for every page.

Each entry of ``PAGES`` names a page and how to pick its URL from the seeded
clinic; add an entry to benchmark another page.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy import select

from app.analysis.chart import forget_redrawn
from app.core.config import Settings
from app.core.db import dispose_engines, session_factory
from app.core.migrate import upgrade_database
from app.demo.seed import synthetic_csv
from app.identity.roles import Role
from app.main import create_app
from app.recordings.models import Recording
from app.visits.models import Visit
from benchmarks.seed_service import SeedSize, seed
from benchmarks.service import FIFTEEN_MINUTES, latencies_ms, percentile
from tests.service.accounts import add_user, log_in
from tests.support.keys import install_test_keys
from tests.support.services import create_scratch_database, drop_scratch_database, ensure_postgres

install_test_keys()  # a database other than the embedded SQLite needs its own keys

TARGET_P95_MS = 100.0
PAGE_SIZE = 50


@dataclass(frozen=True)
class Clinic:
    """The seeded records a page's URL is picked from."""

    patient_ids: list[int]
    visit_ids: list[int]
    recording_ids: list[int]
    analysed_recording_id: int = 0  # a real 15-minute upload, analysed, with its raw file


@dataclass(frozen=True)
class Page:
    name: str
    url: Callable[[Clinic, random.Random], str]
    role: Role = Role.CLINICIAN
    cold: bool = False  # forget the re-read signals before each request


PAGES: list[Page] = [
    Page("/patients (page 1)", lambda clinic, rng: "/patients"),
    Page(
        "/patients (a later page)",
        lambda clinic, rng: (
            f"/patients?page={rng.randrange(2, len(clinic.patient_ids) // PAGE_SIZE)}"
        ),
    ),
    Page(
        "/patients?q= (a search)",
        lambda clinic, rng: f"/patients?q=Patient+{rng.randrange(10, 99)}",
    ),
    Page("/patients/{id}", lambda clinic, rng: f"/patients/{rng.choice(clinic.patient_ids)}"),
    Page("/visits/{id}", lambda clinic, rng: f"/visits/{rng.choice(clinic.visit_ids)}"),
    Page("/patients (admin, page 1)", lambda clinic, rng: "/patients", role=Role.ADMIN),
    Page(
        "/patients/{id}/visits/new",
        lambda clinic, rng: f"/patients/{rng.choice(clinic.patient_ids)}/visits/new",
    ),
    Page(
        "/visits/{id}/upload", lambda clinic, rng: f"/visits/{rng.choice(clinic.visit_ids)}/upload"
    ),
    Page("/admin/users", lambda clinic, rng: "/admin/users", role=Role.ADMIN),
    Page("/admin/export", lambda clinic, rng: "/admin/export", role=Role.ADMIN),
    Page("/admin/audit", lambda clinic, rng: "/admin/audit", role=Role.ADMIN),
    Page(
        "/admin/audit?patient=",
        lambda clinic, rng: f"/admin/audit?patient={rng.choice(clinic.patient_ids)}",
        role=Role.ADMIN,
    ),
    Page(
        "/recordings/{id} (15 min, chart)",
        lambda clinic, rng: f"/recordings/{clinic.analysed_recording_id}",
    ),
    Page(
        "/recordings/{id} (15 min, cold)",
        lambda clinic, rng: f"/recordings/{clinic.analysed_recording_id}",
        cold=True,
    ),
    # The seeded runs have no raw file, so these two render without the chart.
    Page("/recordings/{id}", lambda clinic, rng: f"/recordings/{rng.choice(clinic.recording_ids)}"),
    Page(
        "/recordings/{id}/report",
        lambda clinic, rng: f"/recordings/{rng.choice(clinic.recording_ids)}/report",
    ),
]


def seeded_clinic(database_url: str, patient_ids: list[int]) -> Clinic:
    with session_factory(database_url)() as session:
        visit_ids = list(session.scalars(select(Visit.id).where(Visit.patient_id.in_(patient_ids))))
        recording_ids = list(
            session.scalars(select(Recording.id).where(Recording.visit_id.in_(visit_ids)))
        )
    return Clinic(patient_ids=patient_ids, visit_ids=visit_ids, recording_ids=recording_ids)


def report(name: str, times: list[float]) -> None:
    p50, p95 = statistics.median(times), percentile(times, 95)
    verdict = "meets" if p95 < TARGET_P95_MS else "misses"
    print(f"{name:<32} p50 {p50:7.2f} ms   p95 {p95:7.2f} ms   ({verdict} p95 < 100 ms)")


def fetch(client: TestClient, path: str) -> None:
    response = client.get(path, follow_redirects=False)
    if response.status_code != 200:
        raise RuntimeError(f"GET {path}: {response.status_code} {response.text[:300]}")


def page_latencies(client: TestClient, page: Page, clinic: Clinic, requests: int) -> list[float]:
    rng = random.Random(1)

    def call() -> None:
        if page.cold:
            forget_redrawn()
        fetch(client, page.url(clinic, rng))

    return latencies_ms(call, requests)


def analysed_upload(client: TestClient, token: str, visit_id: int) -> int:
    """A real 15-minute 100 Hz recording uploaded through the API and analysed; its id."""
    form = {"re_mm": "90", "r0_mm": "60", "limb": "left", "affected": "true"}
    files = {"file": ("bench.csv", synthetic_csv(FIFTEEN_MINUTES), "text/csv")}
    bearer = {"Authorization": f"Bearer {token}"}
    accepted = client.post(
        f"/api/v1/visits/{visit_id}/recordings", data=form, files=files, headers=bearer
    )
    if accepted.status_code != 202:
        raise RuntimeError(f"upload: {accepted.status_code} {accepted.text[:300]}")
    run_id = accepted.json()["analysis_run_id"]
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        status = client.get(f"/api/v1/analysis-runs/{run_id}", headers=bearer).json()["status"]
        if status in {"succeeded", "failed"}:
            if status == "failed":
                raise RuntimeError("the benchmark's own upload failed to analyse")
            return accepted.json()["recording_id"]
        time.sleep(0.1)
    raise RuntimeError("the benchmark's own upload was not analysed in 120 s")


def run(database_url: str, requests: int, pages: list[Page] = PAGES) -> None:
    with tempfile.TemporaryDirectory() as data_dir:
        settings = Settings(
            env="development",
            database_url=database_url,
            redis_url=None,
            data_dir=Path(data_dir),
            seed_demo=False,
        )
        start = time.perf_counter()
        seeded = seed(database_url, SeedSize())
        print(f"seeded {len(seeded.patient_ids)} patients, {seeded.runs} runs "
              f"in {time.perf_counter() - start:.1f} s")  # fmt: skip
        clinic = seeded_clinic(database_url, seeded.patient_ids)
        app = create_app(settings)
        clients: dict[Role, TestClient] = {}
        tokens: dict[Role, str] = {}
        for role in {page.role for page in pages}:
            user = add_user(database_url, (role,), label=f"bench-pages-{role.value}")
            # https: outside the embedded mode the session cookie is Secure.
            clients[role] = TestClient(app, base_url="https://testserver")
            tokens[role] = log_in(clients[role], user.email)
            # Pages use the browser's cookie: no bearer header.
            clients[role].headers.pop("X-CSRF-Token", None)
        if any(page.cold or "15 min" in page.name for page in pages):
            clinic = replace(
                clinic,
                analysed_recording_id=analysed_upload(
                    clients[Role.CLINICIAN], tokens[Role.CLINICIAN], clinic.visit_ids[0]
                ),
            )
        for page in pages:
            report(page.name, page_latencies(clients[page.role], page, clinic, requests))
        for client in clients.values():
            client.close()


def main() -> None:
    parser = argparse.ArgumentParser(description="chamberlab page benchmark")
    parser.add_argument("--database-url", help="a migrated, empty PostgreSQL database")
    parser.add_argument("--requests", type=int, default=200)
    args = parser.parse_args()
    reason = ensure_postgres()
    if reason is not None:
        sys.exit(f"benchmark needs PostgreSQL: {reason}")
    if args.database_url:
        run(args.database_url, args.requests)
        return
    database = create_scratch_database("chamberlab_bench")
    try:
        upgrade_database(database.url)
        run(database.url, args.requests)
    finally:
        dispose_engines()
        drop_scratch_database(database)


if __name__ == "__main__":
    main()
