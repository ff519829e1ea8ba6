"""One's own account in the browser's way: the forced change of a temporary password, the
password change, and the CSRF token bound to the session (a planted cookie forges nothing)."""

from __future__ import annotations

import re
import uuid
from collections.abc import Callable

from fastapi.testclient import TestClient

from app.identity.roles import Role
from tests.service.accounts import TEST_PASSWORD, add_user, log_in

CSRF_FIELD = re.compile(r'name="csrf_token" value="([0-9a-f]{64})"')
OWN = "willow ember quarry 95"
TEMPORARY = "heron slate meadow 71"


def token_on(client: TestClient, path: str) -> str:
    found = CSRF_FIELD.search(client.get(path).text)
    assert found, path
    return found.group(1)


def page_log_in(client: TestClient, email: str, password: str, next: str = "/patients"):
    data = {"email": email, "password": password, "next": next}
    return client.post(
        "/login", data={**data, "csrf_token": token_on(client, "/login")}, follow_redirects=False
    )


def temporary_account(url: str, make_client: Callable[..., TestClient]) -> str:
    """A therapist account whose password an admin has just reset; its e-mail."""
    user = add_user(url, (Role.THERAPIST,), label="reset")
    admin = make_client(url)
    log_in(admin, add_user(url, (Role.ADMIN,), label="admin").email)
    answer = admin.patch(f"/api/v1/users/{user.id}", json={"password": TEMPORARY})
    assert answer.status_code == 200
    return user.email


def test_a_temporary_password_leads_every_page_to_the_password_change(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    email = temporary_account(sqlite_url, make_client)
    client = make_client(sqlite_url)
    answer = page_log_in(client, email, TEMPORARY, next="/patients")
    assert answer.status_code == 303
    assert answer.headers["location"] == "/account?next=%2Fpatients"
    for path in ("/patients", "/patients/new", "/admin/users"):
        page = client.get(path, follow_redirects=False)
        assert page.status_code == 303, path
        assert page.headers["location"].startswith("/account?next="), path
    assert client.get("/api/v1/patients").json()["code"] == "password_change_required"
    account = client.get("/account")
    assert account.status_code == 200 and "set by an administrator" in account.text
    token = CSRF_FIELD.search(account.text).group(1)
    weak = client.post(
        "/account/password",
        data={
            "csrf_token": token,
            "current_password": TEMPORARY,
            "new_password": "password123456",
            "new_password_repeat": "password123456",
        },
        follow_redirects=False,
    )
    assert weak.status_code == 422 and "too common" in weak.text
    changed = client.post(
        "/account/password",
        data={
            "csrf_token": token,
            "current_password": TEMPORARY,
            "new_password": OWN,
            "new_password_repeat": OWN,
            "next": "/patients",
        },
        follow_redirects=False,
    )
    assert changed.status_code == 303 and changed.headers["location"] == "/patients"
    # The reset suspended the clinical role: it waits for a clinician, not the admin.
    assert client.get("/patients").status_code == 403
    assert "waiting for a clinician's confirmation:\n  therapist" in client.get("/account").text
    clinician = make_client(sqlite_url)
    log_in(clinician, add_user(sqlite_url, (Role.CLINICIAN,), label="colleague").email)
    user_id = client.get("/api/v1/auth/me").json()["id"]
    confirmed = clinician.post(f"/api/v1/users/{user_id}/role-proposals/confirm")
    assert confirmed.status_code == 200
    assert client.get("/patients").status_code == 200


def test_the_account_page_changes_the_password_and_ends_the_other_sessions(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,), label="self")
    here, elsewhere = make_client(sqlite_url), make_client(sqlite_url)
    for client in (here, elsewhere):
        assert page_log_in(client, user.email, TEST_PASSWORD).status_code == 303
    wrong = here.post(
        "/account/password",
        data={
            "csrf_token": token_on(here, "/account"),
            "current_password": "not my password",
            "new_password": OWN,
            "new_password_repeat": OWN,
        },
    )
    assert wrong.status_code == 422 and "This is not your current password." in wrong.text
    done = here.post(
        "/account/password",
        data={
            "csrf_token": token_on(here, "/account"),
            "current_password": TEST_PASSWORD,
            "new_password": OWN,
            "new_password_repeat": OWN,
        },
        follow_redirects=False,
    )
    assert done.headers["location"] == "/account?done=password"
    assert here.get("/patients", follow_redirects=False).status_code == 200
    assert (
        elsewhere.get("/patients", follow_redirects=False).headers["location"].startswith("/login")
    )


def test_a_planted_csrf_cookie_cannot_forge_an_admins_form(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    """Cookie tossing: an insider gets a nonce and its log-in form token from the server, plants
    the nonce in an admin's browser (e.g. from a sibling sub-domain) and posts the admin a form
    with that token."""
    admin_user = add_user(sqlite_url, (Role.ADMIN,), label="victim")
    attacker = make_client(sqlite_url)
    planted_token = token_on(attacker, "/login")
    planted_nonce = attacker.cookies.get("chamberlab_csrf")
    admin = make_client(sqlite_url)
    assert page_log_in(admin, admin_user.email, TEST_PASSWORD).status_code == 303
    admin.cookies.set("chamberlab_csrf", planted_nonce)
    email = f"insider-{uuid.uuid4().hex[:6]}@clinic.test"
    forged = admin.post(
        "/admin/users/new",
        data={
            "csrf_token": planted_token,
            "name": "Insider",
            "email": email,
            "roles": ["admin"],
            "password": OWN,
            "password_repeat": OWN,
        },
        follow_redirects=False,
    )
    assert forged.status_code == 403
    # Another session's token forges nothing either; the session's own does the work.
    other = make_client(sqlite_url)
    log_in(other, add_user(sqlite_url, (Role.ADMIN,), label="other").email)
    form = {"name": "Insider", "email": email, "roles": ["admin"]}
    form |= {"password": OWN, "password_repeat": OWN}
    other_token = other.headers["X-CSRF-Token"]
    refused = admin.post("/admin/users/new", data={**form, "csrf_token": other_token})
    assert refused.status_code == 403
    own = admin.post(
        "/admin/users/new",
        data={**form, "csrf_token": token_on(admin, "/admin/users/new")},
        follow_redirects=False,
    )
    assert own.status_code == 303
