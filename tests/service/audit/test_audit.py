"""The audit log: the rows of a typical session, append-only storage, filtered reading."""

from __future__ import annotations

import uuid
from collections.abc import Callable
from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import delete, select, text, update
from sqlalchemy.exc import DBAPIError

from app.audit.models import AuditEvent
from app.audit.service import record_list_view
from app.audit_log.redaction import IDENTIFYING_FIELDS, REDACTED, audit_event_out
from app.core.db import get_engine, session_factory, utcnow
from app.identity.roles import Role
from tests.service.accounts import Account, add_user, log_in
from tests.service.records import new_patient, patient_fields

AUDIT = "/api/v1/audit-events"


def events_of(database_url: str, *actor_ids: int) -> list[AuditEvent]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent).where(AuditEvent.actor_id.in_(actor_ids))
        return list(session.scalars(query.order_by(AuditEvent.id)))


def test_a_typical_session_leaves_one_row_per_access_and_change(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    clinician = add_user(postgres_url, (Role.CLINICIAN,))
    admin = add_user(postgres_url, (Role.ADMIN,))
    client = make_client(postgres_url)
    log_in(client, clinician.email)
    patient = client.post("/api/v1/patients", json=patient_fields(name="Jan Novak")).json()
    pid = patient["id"]
    client.get(f"/api/v1/patients/{pid}")
    client.get("/api/v1/patients", params={"q": patient["study_code"]})
    client.patch(f"/api/v1/patients/{pid}", json={"stage": "III", "name": "Jan Novák"})
    visit = client.post(
        f"/api/v1/patients/{pid}/visits", json={"visit_at": "2026-02-01T10:00:00+01:00"}
    ).json()
    client.get(f"/api/v1/patients/{pid}/visits")
    client.post("/api/v1/auth/logout")
    admin_client = make_client(postgres_url)
    log_in(admin_client, admin.email)
    assert admin_client.delete(f"/api/v1/patients/{pid}").status_code == 204

    rows = [
        (e.actor_id, e.action, e.entity_type, e.entity_id, e.patient_id)
        for e in events_of(postgres_url, clinician.id, admin.id)
    ]
    c, a, p, v = clinician.id, admin.id, str(pid), str(visit["id"])
    assert rows == [
        (c, "login", "user", str(c), None),
        (c, "create", "patient", p, pid),
        (c, "view", "patient", p, pid),
        (c, "view", "patient", None, None),  # the list, naming the patient in its detail
        (c, "update", "patient", p, pid),
        (c, "create", "visit", v, pid),
        (c, "view", "visit", None, pid),
        (c, "logout", "user", str(c), None),
        (a, "login", "user", str(a), None),
        (a, "delete", "patient", p, pid),
    ]
    events = events_of(postgres_url, clinician.id, admin.id)
    update_event = events[4]
    assert update_event.old == {"name": "Jan Novak", "stage": "II"}
    assert update_event.new == {"name": "Jan Novák", "stage": "III"}
    assert events[1].new["name"] == "Jan Novak"
    assert events[-1].old["stage"] == "III"  # the deleted record survives in the log
    assert events[5].new["visit_at"] == "2026-02-01T10:00:00+01:00"


def test_an_unchanged_update_writes_no_change_row(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    patient = new_patient(postgres_url, accounts["clinician"].user, stage="I")
    before = len(events_of(postgres_url, accounts["clinician"].user.id))
    response = pg_client.patch(
        f"/api/v1/patients/{patient.id}", json={"stage": "I"}, headers=accounts["clinician"].headers
    )
    assert response.status_code == 200
    assert len(events_of(postgres_url, accounts["clinician"].user.id)) == before


@pytest.mark.parametrize("statement", ["update", "delete"])
def test_the_database_refuses_to_change_audit_rows(postgres_url: str, statement: str) -> None:
    with session_factory(postgres_url)() as session:
        event = AuditEvent(action="view", entity_type="patient", entity_id="1")
        session.add(event)
        session.commit()
        change = (
            update(AuditEvent).where(AuditEvent.id == event.id).values(detail="tampered")
            if statement == "update"
            else delete(AuditEvent).where(AuditEvent.id == event.id)
        )
        with pytest.raises(DBAPIError, match="append-only"):
            session.execute(change)
            session.commit()
        session.rollback()
        assert session.get(AuditEvent, event.id).detail is None


def test_sqlite_is_append_only_too(sqlite_url: str) -> None:
    engine = get_engine(sqlite_url)
    with engine.begin() as connection:
        connection.execute(
            text(
                "INSERT INTO audit_event (occurred_at, action, entity_type) "
                "VALUES (:t, 'view', 'x')"
            ),
            {"t": utcnow().isoformat()},
        )
    with pytest.raises(DBAPIError, match="append-only"), engine.begin() as connection:
        connection.execute(text("UPDATE audit_event SET detail = 'tampered'"))
    with pytest.raises(DBAPIError, match="append-only"), engine.begin() as connection:
        connection.execute(text("DELETE FROM audit_event"))


def test_admins_read_the_log_filtered_and_without_identifying_values(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    clinician = accounts["clinician"]
    started = utcnow()
    patient = new_patient(postgres_url, clinician.user, name="Olga Ivanova")
    pg_client.get(f"/api/v1/patients/{patient.id}", headers=clinician.headers)
    params = {"patient_id": patient.id, "user_id": clinician.user.id}

    def read(role: str, **extra: object) -> list[dict]:
        response = pg_client.get(AUDIT, params={**params, **extra}, headers=accounts[role].headers)
        assert response.status_code == 200
        return response.json()["items"]

    admin_view = read("admin")
    assert [e["action"] for e in admin_view] == ["view", "create"]  # newest first
    assert admin_view[1]["new"]["name"] == "[redacted]"
    assert admin_view[1]["new"]["stage"] == "II"
    assert read("admin_clinician")[1]["new"]["name"] == "Olga Ivanova"
    assert [e["action"] for e in read("admin", action="create")] == ["create"]
    later = (utcnow() + timedelta(minutes=1)).isoformat()
    assert read("admin", since=later) == []
    assert len(read("admin", since=started.isoformat(), until=later)) == 2
    assert pg_client.get(AUDIT, headers=clinician.headers).status_code == 403


def test_identifying_values_of_every_audited_kind_are_redacted_for_non_clinical_readers() -> None:
    for entity_type, hidden in IDENTIFYING_FIELDS.items():
        values = {name: f"secret {name}" for name in hidden} | {"kept": "visible"}
        event = AuditEvent(
            id=1,
            occurred_at=utcnow(),
            action="update",
            entity_type=entity_type,
            old=values,
            new=values,
        )
        for side in ("old", "new"):
            redacted = getattr(audit_event_out(event, reader_is_clinical=False), side)
            assert redacted == {name: REDACTED for name in hidden} | {"kept": "visible"}
            assert getattr(audit_event_out(event, reader_is_clinical=True), side) == values


def test_a_list_view_is_one_row_found_by_each_patient_it_names_and_no_other(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    clinician = accounts["clinician"]
    tag = uuid.uuid4().hex[:8]
    listed = [new_patient(postgres_url, clinician.user, name=f"Listed {tag}") for _ in range(2)]
    outside = new_patient(postgres_url, clinician.user, name=f"Elsewhere {tag}")
    answer = pg_client.get(
        "/api/v1/patients", params={"q": f"listed {tag}"}, headers=clinician.headers
    )
    assert sorted(p["id"] for p in answer.json()["items"]) == sorted(p.id for p in listed)

    def views_naming(patient_id: int) -> list[str]:
        params = {"patient_id": patient_id, "user_id": clinician.user.id, "action": "view"}
        response = pg_client.get(AUDIT, params=params, headers=accounts["admin"].headers)
        assert response.status_code == 200
        return [e["detail"] for e in response.json()["items"] if e["entity_id"] is None]

    in_order = sorted(listed, key=lambda patient: patient.study_code)
    one_row = [f"list of 2 patients shown: #{in_order[0].id} #{in_order[1].id}"]
    assert views_naming(listed[0].id) == views_naming(listed[1].id) == one_row
    assert views_naming(outside.id) == []
    # An id whose digits begin another's is not taken for it.
    with session_factory(postgres_url)() as session:
        record_list_view(
            session, actor=clinician.user, entity_type="patient", patient_ids=[outside.id * 10 + 1]
        )
        session.commit()
    assert views_naming(outside.id) == []
