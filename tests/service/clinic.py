"""A small clinic for the upload, analysis, trend, export and simulation tests.

``Clinic`` wraps an app client with one logged-in account per role set, a
patient and a visit, and knows how to upload a synthetic recording and wait
for its analysis (the ``make_clinic`` and ``sqlite_clinic`` fixtures build one).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.demo.seed import synthetic_csv
from app.jobs.dispatcher import InProcessDispatcher, app_dispatcher
from app.main import API_PREFIX
from app.patients.models import Patient
from app.visits.models import Visit
from estimator.synthetic import DemoParameters
from tests.service.accounts import Account

# Short and coarse, so that each analysis takes a fraction of a second.
FAST_RECORDING = DemoParameters(
    pressures_mmhg=(50.0, 80.0), hold_s=120.0, pause_s=40.0, lead_s=30.0, sampling_hz=20.0
)
GEOMETRY_FORM = {"re_mm": "90", "r0_mm": "60", "limb": "left", "affected": "true"}
RUN_TIMEOUT_S = 60.0


def recording_csv(params: DemoParameters = FAST_RECORDING) -> bytes:
    return synthetic_csv(params)


@dataclass
class Clinic:
    client: TestClient
    settings: Settings
    accounts: dict[str, Account]
    patient: Patient
    visit: Visit

    def headers(self, role: str = "clinician") -> dict[str, str]:
        return self.accounts[role].headers

    def upload(
        self,
        data: bytes,
        *,
        visit_id: int | None = None,
        filename: str = "recording.csv",
        role: str = "clinician",
        **form: str,
    ):
        fields = {**GEOMETRY_FORM, **form}
        return self.client.post(
            f"{API_PREFIX}/visits/{visit_id or self.visit.id}/recordings",
            files={"file": (filename, data, "text/csv")},
            data=fields,
            headers=self.headers(role),
        )

    def run(self, run_id: int) -> dict[str, Any]:
        response = self.client.get(f"{API_PREFIX}/analysis-runs/{run_id}", headers=self.headers())
        assert response.status_code == 200, response.text
        return response.json()

    def wait_for_run(self, run_id: int, timeout_s: float = RUN_TIMEOUT_S) -> dict[str, Any]:
        """Poll the run until it has finished, as a client would."""
        dispatcher = app_dispatcher(self.client.app)
        if isinstance(dispatcher, InProcessDispatcher):
            dispatcher.wait_idle()
        deadline = time.monotonic() + timeout_s
        while True:
            run = self.run(run_id)
            if run["status"] in {"succeeded", "failed"} or time.monotonic() > deadline:
                return run
            time.sleep(0.1)


def stop_dispatcher(client: TestClient) -> None:
    stop_app_dispatcher(client.app)


def stop_app_dispatcher(app: FastAPI) -> None:
    """Stop the app's in-process jobs and sweeper, if it started them, before its database
    goes."""
    dispatcher = getattr(app.state, "dispatcher", None)
    if dispatcher is not None:
        dispatcher.stop()
