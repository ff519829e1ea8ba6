"""Refused requests, reads of the audit log and reads of the user list each write one audit
row, naming the route and never a query value that could identify someone."""

from __future__ import annotations

import uuid
from datetime import datetime

from fastapi.testclient import TestClient
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory, utcnow
from tests.service.accounts import Account
from tests.service.records import new_patient


def rows_since(database_url: str, started: datetime, **where: object) -> list[AuditEvent]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent).where(AuditEvent.occurred_at >= started)
        for name, value in where.items():
            column = getattr(AuditEvent, name)
            query = query.where(column.is_(None) if value is None else column == value)
        return list(session.scalars(query.order_by(AuditEvent.id)))


def test_a_request_without_a_session_is_audited_without_its_query(
    make_client, postgres_url: str
) -> None:
    anonymous = make_client(postgres_url)  # no cookie of an earlier log-in
    started = utcnow()
    marker = f"Olga-{uuid.uuid4().hex[:6]}"
    response = anonymous.get("/api/v1/patients", params={"q": marker})
    assert response.status_code == 401
    rows = rows_since(postgres_url, started, action="refused", actor_id=None)
    mine = [row for row in rows if row.detail == "GET /api/v1/patients -> 401"]
    assert len(mine) == 1
    assert not any(marker in (row.detail or "") for row in rows)


def test_a_forbidden_request_is_audited_with_who_asked(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    therapist = accounts["therapist"]
    started = utcnow()
    response = pg_client.get("/api/v1/audit-events", headers=therapist.headers)
    assert response.status_code == 403
    rows = rows_since(postgres_url, started, actor_id=therapist.user.id)
    assert [(row.action, row.entity_type, row.detail) for row in rows] == [
        ("refused", "request", "GET /api/v1/audit-events -> 403")
    ]


def test_a_refused_log_in_is_audited_once(make_client, postgres_url: str) -> None:
    started = utcnow()
    email = f"nobody-{uuid.uuid4().hex[:6]}@clinic.test"
    response = make_client(postgres_url).post(
        "/api/v1/auth/login", json={"email": email, "password": "x" * 12}
    )
    assert response.status_code == 401
    refused = rows_since(postgres_url, started, action="refused")
    assert not [row for row in refused if "/auth/login" in (row.detail or "")]
    assert rows_since(postgres_url, started, action="login_failed")


def test_reading_the_audit_log_is_audited_with_the_filters_named(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    admin, clinician = accounts["admin"], accounts["clinician"]
    patient = new_patient(postgres_url, clinician.user)
    started = utcnow()
    params = {"patient_id": patient.id, "action": "view"}
    assert pg_client.get("/api/v1/audit-events", params=params, headers=admin.headers).is_success
    page = pg_client.get(
        "/admin/audit", params={"patient": patient.study_code}, headers=admin.headers
    )
    assert page.status_code == 200
    rows = rows_since(postgres_url, started, actor_id=admin.user.id, entity_type="audit_log")
    # Not rows of the patient's own history (patient_id empty): reads of the log itself.
    assert [(row.action, row.detail, row.patient_id) for row in rows] == [
        ("view", "GET /api/v1/audit-events filtered by action, patient_id", None),
        ("view", "GET /admin/audit filtered by patient", None),
    ]
    assert not any(patient.study_code in (row.detail or "") for row in rows)


def test_reading_the_user_list_is_audited(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    admin = accounts["admin"]
    started = utcnow()
    assert pg_client.get("/api/v1/users", headers=admin.headers).is_success
    assert pg_client.get("/admin/users", headers=admin.headers).status_code == 200
    rows = rows_since(postgres_url, started, actor_id=admin.user.id, entity_type="user")
    assert [(row.action, row.detail) for row in rows] == [
        ("view", "GET /api/v1/users"),
        ("view", "GET /admin/users"),
    ]


def test_a_refusal_on_the_embedded_database_is_audited(
    sqlite_url: str, make_client, make_account
) -> None:
    therapist = make_account(sqlite_url, ("therapist",))
    client = make_client(sqlite_url)
    started = utcnow()
    assert client.get("/api/v1/users", headers=therapist.headers).status_code == 403
    rows = rows_since(sqlite_url, started, action="refused")
    assert [(row.actor_id, row.detail) for row in rows] == [
        (therapist.user.id, "GET /api/v1/users -> 403")
    ]
