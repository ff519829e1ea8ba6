"""What the patient list's cost is made of: the same requests with its audit row, with a row
per patient shown (as it was audited before), and with none.

    .venv/bin/python -m benchmarks.patient_list [--patients 60] [--requests 30] [--rounds 3]
    .venv/bin/python -m benchmarks.patient_list --seeded [--requests 30] [--rounds 3]

A scratch SQLite clinic with ``--patients`` patients (no visits); with ``--seeded`` a
scratch PostgreSQL database with the benchmark data set instead (benchmarks/seed_service.py:
1,000 patients, 10,000 visits, 20,000 runs), whose list shows each patient's course, and
the course summaries of a page of 50 are also timed alone (``course_summaries``, over
the first ten pages in turn). The list page (``/patients``, 50
rows) and the API list (``limit=50``) are fetched in-process, and each request's processor
time is measured in three ways, taken in turn for ``--rounds`` rounds so that the
machine's drift falls on all three alike: as served (one audit row per view naming the
patients shown), with a row per patient shown instead, and with no audit row (here only,
to measure its share; the service always writes it). Prints the median processor
milliseconds of each.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import select

import app.patients.service as patients_service
from app.audit.service import record_views
from app.core.config import Settings
from app.core.db import dispose_engines, session_factory
from app.core.migrate import upgrade_database
from app.identity.models import User
from app.identity.roles import Role
from app.main import create_app
from app.patients.models import Patient
from app.trends.service import course_summaries
from benchmarks.seed_service import SeedSize, seed
from tests.service.accounts import add_user, log_in
from tests.support.keys import install_test_keys
from tests.support.services import create_scratch_database, drop_scratch_database, ensure_postgres

ROUTES = {"page /patients": "/patients", "API /patients": "/api/v1/patients?limit=50"}


def processor_ms(client: TestClient, path: str, requests: int) -> float:
    spent = []
    for _ in range(requests):
        started = time.process_time()
        answer = client.get(path)
        spent.append(time.process_time() - started)
        assert answer.status_code == 200, answer.text
    return statistics.median(spent) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--patients", type=int, default=60)
    parser.add_argument("--requests", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--seeded", action="store_true", help="PostgreSQL with the benchmark data set"
    )
    args = parser.parse_args()
    if not args.seeded:
        root = Path(tempfile.mkdtemp(prefix="chamberlab-patient-list-"))
        url = f"sqlite:///{root / 'db.sqlite'}"
        upgrade_database(url)
        measure(url, args, Settings(env="embedded", database_url=url, data_dir=root / "data"))
        return
    install_test_keys()  # a database other than the embedded SQLite needs its own keys
    reason = ensure_postgres()
    if reason is not None:
        sys.exit(f"--seeded needs PostgreSQL: {reason}")
    database = create_scratch_database("chamberlab_bench_list")
    try:
        upgrade_database(database.url)
        seed(database.url, SeedSize())
        with tempfile.TemporaryDirectory() as data_dir:
            settings = Settings(
                env="development", database_url=database.url, redis_url=None,
                data_dir=Path(data_dir),
            )  # fmt: skip
            measure(database.url, args, settings)
    finally:
        dispose_engines()
        drop_scratch_database(database)


def summaries_ms(url: str, user_id: int, *, rounds: int) -> float:
    """Median processor time of ``course_summaries`` for a page of 50 (pages 1-10 in turn)."""
    spent = []
    with session_factory(url)() as session:
        user = session.get(User, user_id)
        assert user is not None
        by_code = select(Patient).order_by(Patient.study_code)
        pages = [list(session.scalars(by_code.limit(50).offset(50 * n))) for n in range(10)]
        for _ in range(rounds + 1):  # the first round warms the caches
            for page in pages:
                started = time.process_time()
                course_summaries(session=session, patients=page, user=user)
                spent.append(time.process_time() - started)
    return statistics.median(spent[len(pages) :]) * 1000


def measure(url: str, args: argparse.Namespace, settings: Settings) -> None:
    settings = settings.model_copy(update={"seed_demo": False})
    # https: outside the embedded mode the session cookie is Secure.
    client = TestClient(create_app(settings), base_url="https://testserver")
    user = add_user(url, (Role.CLINICIAN,), label="bench-list")
    token = log_in(client, user.email)
    client.headers["Authorization"] = f"Bearer {token}"
    if args.seeded:
        alone = summaries_ms(url, user.id, rounds=5)
        print(f"course summaries of a page of 50, processor: {alone:.1f} ms")
    for i in range(0 if args.seeded else args.patients):
        created = client.post(
            "/api/v1/patients",
            json={
                "study_code": f"P{i:04d}", "name": f"Patient {i}", "diagnosis": "lymphoedema",
                "sex": "female", "affected_side": "left", "stage": "II",
            },
        )  # fmt: skip
        assert created.status_code == 201, created.text
    trail = type(patients_service.TRAIL)
    as_served = trail.viewed_all

    def row_per_patient(self: Any, session: Any, actor: Any, records: Any, **_: Any) -> None:
        shown = [(record.id, self.patient_of(record)) for record in records]
        record_views(session, actor=actor, entity_type=self.entity_type, shown=shown)

    ways: dict[str, Callable[..., Any]] = {
        "as served (one audit row)": as_served,
        "a row per patient shown": row_per_patient,
        "no audit row": lambda *_, **__: None,
    }
    spent: dict[tuple[str, str], list[float]] = {}
    try:
        for _ in range(args.rounds):
            for way, audit in ways.items():
                trail.viewed_all = audit  # type: ignore[method-assign]
                for name, path in ROUTES.items():
                    spent.setdefault((name, way), []).append(
                        processor_ms(client, path, args.requests)
                    )
    finally:
        trail.viewed_all = as_served  # type: ignore[method-assign]
    for name in ROUTES:
        figures = ", ".join(f"{way} {statistics.median(spent[name, way]):.1f} ms" for way in ways)
        print(f"{name}, processor per request: {figures}")


if __name__ == "__main__":
    main()
