"""What the patient list's cost is made of: the same requests with its audit row, with a row
per patient shown (as it was audited before), and with none.

    .venv/bin/python -m benchmarks.patient_list [--patients 60] [--requests 30] [--rounds 3]

A scratch SQLite clinic with ``--patients`` patients; the list page (``/patients``, 50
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
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

import app.patients.service as patients_service
from app.audit.service import record_views
from app.core.config import Settings
from app.core.migrate import upgrade_database
from app.identity.roles import Role
from app.main import create_app
from tests.service.accounts import add_user, log_in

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
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="chamberlab-patient-list-"))
    url = f"sqlite:///{root / 'db.sqlite'}"
    upgrade_database(url)
    settings = Settings(env="embedded", database_url=url, data_dir=root / "data", seed_demo=False)
    client = TestClient(create_app(settings))
    user = add_user(url, (Role.CLINICIAN,), label="bench-list")
    token = log_in(client, user.email)
    client.headers["Authorization"] = f"Bearer {token}"
    for i in range(args.patients):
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
