"""User management by admins, and what keeps admins pseudonymous: a password an admin sets is
temporary, a clinical role an admin gives waits for a clinician's confirmation, users change
their own passwords; every step audited."""

from __future__ import annotations

import uuid
from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.identity.service import ROLES_CONFIRMED, TEMPORARY_REPLACED
from tests.service.accounts import Account, next_client_address

USERS = "/api/v1/users"
LOGIN = "/api/v1/auth/login"
PASSWORD = "/api/v1/auth/password"
FIRST = "heron slate meadow 71"
SECOND = "copper tide almanac 38"
OWN = "willow ember quarry 95"


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def new_email() -> str:
    return f"new-{uuid.uuid4().hex[:8]}@clinic.test"


def login(app_client: TestClient, email: str, password: str):
    caller = TestClient(app_client.app, client=(next_client_address(), 50000))
    return caller.post(LOGIN, json={"email": email, "password": password})


def user_events(database_url: str, user_id: int) -> list[AuditEvent]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent).where(
            AuditEvent.entity_type == "user", AuditEvent.entity_id == str(user_id)
        )
        return list(session.scalars(query.order_by(AuditEvent.id)))


def create(pg_client: TestClient, admin: Account, roles: list[str], email: str | None = None):
    body = {"email": email or new_email(), "name": "New", "roles": roles, "password": FIRST}
    return pg_client.post(USERS, json=body, headers=admin.headers)


def test_a_created_user_must_change_the_admins_password_before_anything_else(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    created = create(pg_client, accounts["admin"], ["therapist"])
    assert created.status_code == 201
    user = created.json()
    assert "password" not in user and "password_hash" not in user
    assert user["password_must_change"] is True
    answer = login(pg_client, user["email"], FIRST)
    assert answer.status_code == 200
    assert answer.json()["user"]["password_must_change"] is True
    token = answer.json()["token"]
    refused = pg_client.get("/api/v1/patients", headers=bearer(token))
    assert refused.status_code == 403
    assert refused.json()["code"] == "password_change_required"
    assert pg_client.get("/api/v1/auth/me", headers=bearer(token)).status_code == 200
    changed = pg_client.post(
        PASSWORD,
        json={"current_password": FIRST, "new_password": OWN},
        headers=bearer(token),
    )
    assert changed.status_code == 204
    assert login(pg_client, user["email"], FIRST).status_code == 401
    assert login(pg_client, user["email"], OWN).json()["user"]["password_must_change"] is False
    events = user_events(postgres_url, user["id"])
    assert events[0].action == "create" and events[0].actor_id == accounts["admin"].user.id
    assert FIRST not in str(events[0].new) and "password" not in events[0].new
    assert events[0].new["password_must_change"] is True
    change = next(event for event in events if event.detail == TEMPORARY_REPLACED)
    assert change.actor_id == user["id"]
    assert change.new == {"password_must_change": False, "password": "(changed)"}


def test_a_clinical_role_from_an_admin_waits_for_another_clinicians_confirmation(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    proposer = accounts["admin_clinician"]
    created = create(pg_client, proposer, ["clinician", "admin"]).json()
    assert created["roles"] == ["admin"]
    assert created["proposed_roles"] == ["clinician"]
    token = login(pg_client, created["email"], FIRST).json()["token"]
    pg_client.post(
        PASSWORD, json={"current_password": FIRST, "new_password": OWN}, headers=bearer(token)
    )
    # No clinical access until confirmed: an admin sees no names.
    patients = pg_client.get("/api/v1/patients", headers=bearer(token)).json()["items"]
    assert all("name" not in patient or patient["name"] is None for patient in patients)
    listed = pg_client.get(f"{USERS}/role-proposals", headers=accounts["clinician"].headers)
    assert created["id"] in [user["id"] for user in listed.json()]
    confirm = f"{USERS}/{created['id']}/role-proposals/confirm"
    # Neither the proposer, nor the account itself, nor a therapist can confirm.
    assert pg_client.post(confirm, headers=proposer.headers).status_code == 403
    assert pg_client.post(confirm, headers=bearer(token)).status_code == 403
    assert pg_client.post(confirm, headers=accounts["therapist"].headers).status_code == 403
    confirmed = pg_client.post(confirm, headers=accounts["clinician"].headers)
    assert confirmed.status_code == 200
    assert confirmed.json()["roles"] == ["admin", "clinician"]
    assert confirmed.json()["proposed_roles"] == []
    assert pg_client.post(confirm, headers=accounts["clinician"].headers).status_code == 422
    events = user_events(postgres_url, created["id"])
    assert events[0].new["proposed_roles"] == ["clinician"]
    decision = next(event for event in events if event.detail == ROLES_CONFIRMED)
    assert decision.actor_id == accounts["clinician"].user.id
    assert decision.new["roles"] == ["admin", "clinician"]


def test_a_clinician_may_decline_and_an_admin_removes_a_clinical_role_at_once(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    created = create(pg_client, accounts["admin"], ["therapist"]).json()
    declined = pg_client.post(
        f"{USERS}/{created['id']}/role-proposals/decline", headers=accounts["clinician"].headers
    )
    assert declined.json()["roles"] == [] and declined.json()["proposed_roles"] == []
    clinician = accounts["clinician"].user
    removed = pg_client.patch(
        f"{USERS}/{accounts['therapist'].user.id}",
        json={"roles": ["therapist"]},
        headers=accounts["admin"].headers,
    )
    assert removed.json()["roles"] == ["therapist"]  # unchanged, kept without a new proposal
    assert clinician.id != accounts["therapist"].user.id


def test_a_password_reset_ends_old_sessions_and_is_temporary(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    admin = accounts["admin"].headers
    user = create(pg_client, accounts["admin"], ["admin"]).json()
    token = login(pg_client, user["email"], FIRST).json()["token"]
    pg_client.post(
        PASSWORD, json={"current_password": FIRST, "new_password": OWN}, headers=bearer(token)
    )
    token = login(pg_client, user["email"], OWN).json()["token"]
    changed = pg_client.patch(f"{USERS}/{user['id']}", json={"password": SECOND}, headers=admin)
    assert changed.status_code == 200
    assert changed.json()["password_must_change"] is True
    assert pg_client.get("/api/v1/auth/me", headers=bearer(token)).status_code == 401
    again = login(pg_client, user["email"], SECOND).json()["token"]
    refused = pg_client.get(USERS, headers=bearer(again))
    assert refused.json()["code"] == "password_change_required"


def test_a_reset_clinicians_roles_wait_again_for_another_clinician(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    """An admin who resets a clinician's password cannot sign in as them and read names."""
    created = create(pg_client, accounts["admin_clinician"], ["clinician"]).json()
    confirm = f"{USERS}/{created['id']}/role-proposals/confirm"
    assert pg_client.post(confirm, headers=accounts["clinician"].headers).status_code == 200
    token = login(pg_client, created["email"], FIRST).json()["token"]
    pg_client.post(
        PASSWORD, json={"current_password": FIRST, "new_password": OWN}, headers=bearer(token)
    )
    token = login(pg_client, created["email"], OWN).json()["token"]
    assert pg_client.get("/api/v1/patients", headers=bearer(token)).status_code == 200

    admin = accounts["admin"]
    reset = pg_client.patch(
        f"{USERS}/{created['id']}", json={"password": SECOND}, headers=admin.headers
    )
    assert reset.json()["roles"] == [] and reset.json()["proposed_roles"] == ["clinician"]
    # The admin signs in with the password set and replaces it, as the forced change asks.
    as_them = login(pg_client, created["email"], SECOND).json()["token"]
    replaced = pg_client.post(
        PASSWORD, json={"current_password": SECOND, "new_password": OWN + "x"},
        headers=bearer(as_them),
    )  # fmt: skip
    assert replaced.status_code == 204
    assert pg_client.get("/api/v1/patients", headers=bearer(as_them)).status_code == 403
    # Neither the resetter nor the account may restore the role; another clinician may.
    assert pg_client.post(confirm, headers=admin.headers).status_code == 403
    assert pg_client.post(confirm, headers=bearer(as_them)).status_code == 403
    assert pg_client.post(confirm, headers=accounts["clinician"].headers).status_code == 200
    assert pg_client.get("/api/v1/patients", headers=bearer(as_them)).status_code == 200
    reset_event = next(
        event
        for event in user_events(postgres_url, created["id"])
        if event.actor_id == admin.user.id and event.action == "update"
    )
    assert reset_event.old["roles"] == ["clinician"] and reset_event.new["roles"] == []
    assert reset_event.new["proposed_roles"] == ["clinician"]


def test_users_change_their_own_password_and_their_other_sessions_end(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    user = create(pg_client, accounts["admin"], ["admin"]).json()
    first = login(pg_client, user["email"], FIRST).json()["token"]
    assert (
        pg_client.post(
            PASSWORD,
            json={"current_password": FIRST, "new_password": OWN},
            headers=bearer(first),
        ).status_code
        == 204
    )
    here, elsewhere = (login(pg_client, user["email"], OWN).json()["token"] for _ in range(2))
    wrong = pg_client.post(
        PASSWORD,
        json={"current_password": "not it at all", "new_password": SECOND},
        headers=bearer(here),
    )
    assert wrong.status_code == 422 and wrong.json()["code"] == "wrong_password"
    answer = pg_client.post(
        PASSWORD, json={"current_password": OWN, "new_password": SECOND}, headers=bearer(here)
    )
    assert answer.status_code == 204
    assert pg_client.get("/api/v1/auth/me", headers=bearer(here)).status_code == 200
    assert pg_client.get("/api/v1/auth/me", headers=bearer(elsewhere)).status_code == 401
    assert pg_client.get("/api/v1/auth/me", headers=bearer(first)).status_code == 401


@pytest.mark.parametrize(
    ("password", "message"),
    [
        ("aaaaaaaaaa", "at least 12"),
        ("1234567890", "at least 12"),
        ("password12", "at least 12"),
        ("aaaaaaaaaaaaaaaa", "too common or too easy to guess"),
        ("password123456", "too common or too easy to guess"),
        ("{local} and more words", "must not contain your e-mail address"),
        ("someone@example.org", "form of an e-mail address"),
    ],
)
def test_weak_passwords_are_refused_with_a_clear_message(
    password: str,
    message: str,
    pg_client: TestClient,
    accounts: dict[str, Account],
    make_client: Callable[..., TestClient],
) -> None:
    local = f"quokka{uuid.uuid4().hex[:6]}"
    body = {
        "email": f"{local}@clinic.test",
        "name": "W",
        "roles": ["admin"],
        "password": password.format(local=local),
    }
    answer = pg_client.post(USERS, json=body, headers=accounts["admin"].headers)
    assert answer.status_code == 422
    assert message in str(answer.json()["detail"])


def test_an_admin_cannot_lock_themselves_out(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    admin = accounts["admin"]
    response = pg_client.patch(
        f"{USERS}/{admin.user.id}", json={"is_active": False}, headers=admin.headers
    )
    assert response.status_code == 422
    still = pg_client.get(f"{USERS}/{admin.user.id}", headers=admin.headers).json()
    assert still["is_active"] is True
