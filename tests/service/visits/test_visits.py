"""Visits and treatment records: clinicians and therapists write them, every role reads."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from fastapi.testclient import TestClient

from app.patients.date_shift import date_shift_days
from tests.service.accounts import Account
from tests.service.records import new_patient, new_visit
from tests.support.keys import TEST_SECRET_KEY


def visits_url(patient_id: int) -> str:
    return f"/api/v1/patients/{patient_id}/visits"


def test_a_therapist_records_a_visit_keeping_its_local_time_of_day(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    patient = new_patient(postgres_url, accounts["clinician"].user)
    body = {
        "visit_at": "2026-04-07T17:45:00+02:00",
        "ipc_mode": "sequential",
        "ipc_chambers": 3,
        "ipc_pressures_mmhg": [60, 50, 40],
        "ipc_inflation_s": 20,
        "ipc_hold_s": 30,
        "ipc_deflation_s": 10,
        "ipc_session_min": 45,
        "ipc_sessions_per_day": 2,
        "bandaging": "multilayer short-stretch",
        "stockings": "flat-knit class 2",
        "notes": "evening visit",
    }
    headers = accounts["therapist"].headers
    created = pg_client.post(visits_url(patient.id), json=body, headers=headers)
    assert created.status_code == 201, created.text
    read = pg_client.get(f"/api/v1/visits/{created.json()['id']}", headers=headers).json()
    assert read["visit_at"] == "2026-04-07T17:45:00+02:00"
    assert read["ipc_pressures_mmhg"] == [60.0, 50.0, 40.0]
    assert read["notes"] == "evening visit"


def test_one_pressure_per_chamber_is_required(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    author = accounts["clinician"].user
    patient = new_patient(postgres_url, author)
    headers = accounts["clinician"].headers
    bad = {"visit_at": "2026-04-07T09:00:00Z", "ipc_chambers": 4, "ipc_pressures_mmhg": [50, 40]}
    response = pg_client.post(visits_url(patient.id), json=bad, headers=headers)
    assert response.status_code == 422
    assert "2 values for 4 chambers" in response.text
    visit = new_visit(postgres_url, patient, author)  # 4 chambers, 4 pressures
    response = pg_client.patch(
        f"/api/v1/visits/{visit.id}", json={"ipc_chambers": 3}, headers=headers
    )
    assert response.status_code == 422
    assert "4 values for 3 chambers" in response.json()["detail"]


def test_naive_or_implausible_times_are_refused(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    patient = new_patient(postgres_url, accounts["clinician"].user)
    headers = accounts["clinician"].headers
    for visit_at in ("2026-04-07T09:00:00", "0001-01-01T00:00:00+01:00"):
        response = pg_client.post(
            visits_url(patient.id), json={"visit_at": visit_at}, headers=headers
        )
        assert response.status_code == 422, visit_at


def test_visits_list_in_time_order_within_a_range(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    author = accounts["clinician"].user
    patient = new_patient(postgres_url, author)
    days = [20, 3, 11]
    at = {d: datetime(2026, 5, d, 9, tzinfo=UTC) for d in days}
    made = {d: new_visit(postgres_url, patient, author, visit_at=at[d]) for d in days}
    headers = accounts["admin"].headers
    listed = pg_client.get(visits_url(patient.id), headers=headers).json()
    assert [item["id"] for item in listed["items"]] == [made[d].id for d in sorted(days)]
    assert "notes" not in listed["items"][0]  # admins see no free text
    ranged = pg_client.get(
        visits_url(patient.id),
        params={"since": "2026-05-03T09:00:00Z", "until": "2026-05-20T09:00:00Z"},
        headers=accounts["clinician"].headers,
    ).json()
    assert [item["id"] for item in ranged["items"]] == [made[3].id, made[11].id]


def test_admins_see_every_visit_moment_shifted_by_the_patients_secret_offset(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    author = accounts["clinician"].user
    patient = new_patient(postgres_url, author)
    at = {d: datetime(2026, 5, d, 9, tzinfo=UTC) for d in (3, 17)}
    made = {d: new_visit(postgres_url, patient, author, visit_at=at[d]) for d in at}
    shift = timedelta(days=date_shift_days(patient.id, TEST_SECRET_KEY))
    listed = pg_client.get(visits_url(patient.id), headers=accounts["admin"].headers).json()
    seen = {item["id"]: item for item in listed["items"]}
    for day, visit in made.items():
        item = seen[visit.id]
        assert datetime.fromisoformat(item["visit_at"]) == at[day] - shift
        real = pg_client.get(
            f"/api/v1/visits/{visit.id}", headers=accounts["clinician"].headers
        ).json()
        for moment in ("created_at", "updated_at"):  # the record's own moments too
            assert (
                datetime.fromisoformat(item[moment]) == datetime.fromisoformat(real[moment]) - shift
            )
        one = pg_client.get(f"/api/v1/visits/{visit.id}", headers=accounts["admin"].headers)
        assert one.json()["visit_at"] == item["visit_at"]
    # The range an admin asks for is in the dates an admin is shown.
    ranged = pg_client.get(
        visits_url(patient.id),
        params={
            "since": (at[17] - shift).isoformat(),
            "until": (at[17] - shift + timedelta(hours=1)).isoformat(),
        },
        headers=accounts["admin"].headers,
    ).json()
    assert [item["id"] for item in ranged["items"]] == [made[17].id]


def test_therapists_edit_visits_but_not_patients(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    author = accounts["clinician"].user
    patient = new_patient(postgres_url, author)
    visit = new_visit(postgres_url, patient, author)
    headers = accounts["therapist"].headers
    edited = pg_client.patch(
        f"/api/v1/visits/{visit.id}", json={"stockings": "circular-knit class 1"}, headers=headers
    )
    assert edited.status_code == 200
    assert edited.json()["stockings"] == "circular-knit class 1"
    refused = pg_client.patch(
        f"/api/v1/patients/{patient.id}", json={"stage": "III"}, headers=headers
    )
    assert refused.status_code == 403


def test_visits_of_an_unknown_patient_are_404(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    headers = accounts["clinician"].headers
    response = pg_client.post(
        visits_url(2147483000), json={"visit_at": "2026-01-01T10:00:00Z"}, headers=headers
    )
    assert response.status_code == 404
