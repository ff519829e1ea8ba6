"""What the patient list's cost is made of: the same requests with and without its audit rows.

    .venv/bin/python -m benchmarks.patient_list [--patients 60] [--requests 30]

A scratch SQLite clinic with ``--patients`` patients; the list page (``/patients``, 50
rows) and the API list (``limit=50``) are fetched in-process, and each request's processor
time is measured, first as served, then with the list's audit rows left out (here only,
to measure their share; the service always writes them). Prints the median processor
milliseconds of each and the audit rows' share.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient

import app.patients.service as patients_service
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
    served = {name: processor_ms(client, path, args.requests) for name, path in ROUTES.items()}
    trail = type(patients_service.TRAIL)
    writes_rows = trail.viewed_all
    trail.viewed_all = lambda *_, **__: None  # type: ignore[method-assign]
    try:
        bare = {name: processor_ms(client, path, args.requests) for name, path in ROUTES.items()}
    finally:
        trail.viewed_all = writes_rows  # type: ignore[method-assign]
    for name in ROUTES:
        share = 1 - bare[name] / served[name]
        print(
            f"{name}: {served[name]:.1f} ms of processor per request as served, "
            f"{bare[name]:.1f} ms without the audit rows (their share {share:.0%})"
        )


if __name__ == "__main__":
    main()
