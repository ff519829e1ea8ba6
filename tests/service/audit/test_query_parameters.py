"""Reads that take query parameters keep them in their audit row: paging and choices from
fixed lists as given, search terms, names, hospital numbers and dates only as a redaction
marker, stored so (no reader, clinical or not, can get the term back from the trail)."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import select

from app.audit.chain import GENESIS, key_for, row_digest, verify_chain, verify_rows
from app.audit.models import AuditEvent
from app.audit.service import AuditedQuery, redaction_marker
from app.core.db import get_engine, session_factory, utcnow
from tests.service.accounts import Account
from tests.service.records import new_patient, new_visit

AUDIT = "/api/v1/audit-events"


def rows_of(database_url: str, started: datetime, actor_id: int) -> list[AuditEvent]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent).where(
            AuditEvent.occurred_at >= started, AuditEvent.actor_id == actor_id
        )
        return list(session.scalars(query.order_by(AuditEvent.id)))


def stored_text(row: AuditEvent) -> str:
    return f"{row.detail} {row.query} {row.old} {row.new}"


def admin_items(client: TestClient, admin: Account, **params: Any) -> list[dict[str, Any]]:
    response = client.get(AUDIT, params=params, headers=admin.headers)
    assert response.status_code == 200
    return response.json()["items"]


def test_a_patient_search_keeps_its_parameters_with_the_term_redacted(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    clinician = accounts["clinician"]
    name = f"Olga Ivanova {uuid.uuid4().hex[:6]}"
    patient = new_patient(postgres_url, clinician.user, name=name)
    started = utcnow()
    params = {"q": name, "stage": "II", "sex": "female", "limit": 20, "offset": 0}
    answer = pg_client.get("/api/v1/patients", params=params, headers=clinician.headers)
    assert [item["id"] for item in answer.json()["items"]] == [patient.id]

    [row] = rows_of(postgres_url, started, clinician.user.id)
    expected = {
        "q": f"[redacted: {len(name)} characters]",
        "stage": "II",
        "sex": "female",
        "limit": 20,
        "offset": 0,
    }
    assert row.query == expected
    assert row.detail == f"list of 1 patients shown: #{patient.id}"
    assert name not in stored_text(row)
    # Stored only redacted: an admin with a clinical role sees no more than any admin.
    for reader in ("admin", "admin_clinician"):
        [item] = [
            item
            for item in admin_items(pg_client, accounts[reader], user_id=clinician.user.id)
            if item["id"] == row.id
        ]
        assert item["query"] == expected
    page = pg_client.get(
        "/admin/audit", params={"user": str(clinician.user.id)}, headers=accounts["admin"].headers
    )
    assert page.status_code == 200
    assert f"[redacted: {len(name)} characters]" in page.text
    assert name not in page.text


def test_the_list_page_keeps_its_page_and_a_hospital_number_only_redacted(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    therapist = accounts["therapist"]
    number = f"H{uuid.uuid4().int % 10**9:09d}"
    patient = new_patient(postgres_url, accounts["clinician"].user, hospital_number=number)
    started = utcnow()
    page = pg_client.get("/patients", params={"q": number}, headers=therapist.headers)
    assert page.status_code == 200
    assert patient.study_code in page.text
    second = pg_client.get("/patients", params={"page": 2}, headers=therapist.headers)
    assert second.status_code == 200

    first_view, second_view = rows_of(postgres_url, started, therapist.user.id)
    assert first_view.query == {"q": "[redacted: 10 characters]", "limit": 50, "offset": 0}
    assert first_view.detail == f"list of 1 patients shown: #{patient.id}"
    assert number not in stored_text(first_view)
    assert second_view.query == {"limit": 50, "offset": 50}


def test_a_visit_list_keeps_its_paging_and_its_dates_only_redacted(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    clinician = accounts["clinician"]
    patient = new_patient(postgres_url, clinician.user)
    visit = new_visit(postgres_url, patient, clinician.user)
    started = utcnow()
    since = "2026-03-01T00:00:00+00:00"
    answer = pg_client.get(
        f"/api/v1/patients/{patient.id}/visits",
        params={"since": since, "limit": 10},
        headers=clinician.headers,
    )
    assert [item["id"] for item in answer.json()["items"]] == [visit.id]
    recordings = pg_client.get(
        f"/api/v1/visits/{visit.id}/recordings", params={"limb": "left"}, headers=clinician.headers
    )
    assert recordings.status_code == 200

    visits_row, recordings_row = rows_of(postgres_url, started, clinician.user.id)
    assert visits_row.patient_id == patient.id
    assert visits_row.query == {
        "since": redaction_marker("2026-03-01T00:00:00+00:00"),
        "limit": 10,
        "offset": 0,
    }
    assert "2026-03-01" not in stored_text(visits_row)
    assert recordings_row.query == {"limb": "left"}


def test_reads_of_the_audit_log_keep_their_filters_with_free_text_redacted(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    admin = accounts["admin"]
    started = utcnow()
    admin_items(pg_client, admin, patient_id=7, action="view", entity_type="Olga")
    typed = "Olga Ivanova"
    page = pg_client.get(
        "/admin/audit", params={"patient": typed, "action": "view"}, headers=admin.headers
    )
    assert page.status_code == 422  # no patient has this study code
    api_row, page_row = rows_of(postgres_url, started, admin.user.id)
    assert api_row.detail == "GET /api/v1/audit-events filtered by action, entity_type, patient_id"
    assert api_row.query == {
        "patient_id": 7,
        "action": "view",
        "entity_type": "[redacted: 4 characters]",
        "limit": 100,
        "offset": 0,
    }
    assert page_row.detail == "GET /admin/audit filtered by action, patient"
    assert page_row.query == {"patient": "[redacted: 12 characters]", "action": "view", "page": 1}


def test_rows_with_and_without_parameters_keep_the_chain_intact(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    pg_client.get("/api/v1/patients", params={"q": "anyone"}, headers=accounts["clinician"].headers)
    with get_engine(postgres_url).connect() as connection:
        report = verify_chain(connection, key_for(postgres_url))
    assert report.intact, report.problem


def test_a_row_without_parameters_has_the_digest_it_had_before_the_column() -> None:
    key = b"k" * 32
    row = {"occurred_at": utcnow(), "action": "view", "entity_type": "patient", "detail": "x"}
    assert row_digest(key, GENESIS, row) == row_digest(key, GENESIS, {**row, "query": None})
    asked = AuditedQuery({"q": "Olga"}).stored()
    assert row_digest(key, GENESIS, row) != row_digest(key, GENESIS, {**row, "query": asked})


def test_a_changed_query_breaks_the_chain() -> None:
    key = b"k" * 32
    rows: list[dict[str, Any]] = [
        {"id": 1, "action": "view", "entity_type": "patient", "query": {"offset": 0}},
        {"id": 2, "action": "view", "entity_type": "patient", "query": None},
    ]
    prev = GENESIS
    for row in rows:
        row["occurred_at"] = utcnow()
        row["prev_digest"] = prev
        row["digest"] = prev = row_digest(key, prev, row)
    assert verify_rows(rows, key).intact
    for changed in ({"offset": 50}, None):
        tampered = [{**rows[0], "query": changed}, rows[1]]
        report = verify_rows(tampered, key)
        assert report.broken_at == 1
        assert "content does not match" in (report.problem or "")


def test_parameters_not_named_readable_are_redacted_and_absent_ones_left_out() -> None:
    asked = AuditedQuery({"q": "Müller", "page": 3, "sort": None, "other": 12}, {"page"})
    assert asked.stored() == {
        "q": "[redacted: 6 characters]",
        "page": 3,
        "other": "[redacted: 2 characters]",
    }
    assert AuditedQuery({"q": None}).stored() is None
