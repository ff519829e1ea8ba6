"""The admin pages (users, cohort export, audit log) through the app, as a browser posts them."""

from __future__ import annotations

import csv
import html
import io
import re
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory, utcnow
from app.exports.columns import HEADER
from app.identity.models import User
from app.identity.roles import Role
from tests.service.accounts import TEST_PASSWORD, add_user, log_in
from tests.service.records import new_patient

NEW_PASSWORD = "a different long password"
PAGES = ("/admin/users", "/admin/users/new", "/admin/export", "/admin/audit")
SCRIPT = "<script>alert(1)</script>"


@dataclass
class Site:
    """A fresh clinic on SQLite with a signed-in client per role."""

    url: str
    make_client: Callable[..., TestClient]
    users: dict[str, User]
    clients: dict[str, TestClient]

    @property
    def admin(self) -> User:
        return self.users["admin"]

    def client_for(self, user: User, password: str = TEST_PASSWORD) -> TestClient:
        client = self.make_client(self.url)
        log_in(client, user.email, password)
        return client

    def user(self, user_id: int) -> User:
        with session_factory(self.url)() as session:
            return session.get(User, user_id)

    def can_log_in(self, email: str, password: str) -> bool:
        response = self.make_client(self.url).post(
            "/api/v1/auth/login", json={"email": email, "password": password}
        )
        return response.status_code == 200


@pytest.fixture
def site(sqlite_url: str, make_client: Callable[..., TestClient]) -> Site:
    clients = {}
    users = {}
    for role in (Role.ADMIN, Role.CLINICIAN, Role.THERAPIST):
        users[role.value] = add_user(sqlite_url, (role,), label=role.value)
        clients[role.value] = make_client(sqlite_url)
        log_in(clients[role.value], users[role.value].email)
    return Site(sqlite_url, make_client, users, clients)


def page_token(client: TestClient, path: str) -> str:
    """The CSRF token of the form on ``path``, as the browser would submit it."""
    found = re.search(r'name="csrf_token" value="([^"]+)"', client.get(path).text)
    assert found, f"no CSRF field on {path}"
    return found.group(1)


def post_form(client: TestClient, form_page: str, action: str, data: dict):
    """POST ``data`` like the browser: the token from the page's hidden field, no CSRF header."""
    token = page_token(client, form_page)
    client.headers.pop("X-CSRF-Token", None)
    return client.post(action, data={**data, "csrf_token": token}, follow_redirects=False)


def new_user_form(**overrides: object) -> dict[str, object]:
    fields: dict[str, object] = {
        "name": "Nora Example",
        "email": f"nora-{uuid.uuid4().hex[:8]}@clinic.test",
        "roles": ["therapist"],
        "password": TEST_PASSWORD,
        "password_repeat": TEST_PASSWORD,
    }
    return {**fields, **overrides}


def create_through_form(site: Site, **overrides: object) -> int:
    admin = site.clients["admin"]
    response = post_form(admin, "/admin/users/new", "/admin/users/new", new_user_form(**overrides))
    assert response.status_code == 303, response.text
    found = re.fullmatch(r"/admin/users/(\d+)\?done=created", response.headers["location"])
    assert found
    return int(found.group(1))


def form_error(page: str, name: str) -> str:
    found = re.search(rf'<small id="e-{name}" class="field-error"[^>]*>([^<]*)</small>', page)
    assert found, f"no error slot for {name}"
    return html.unescape(found.group(1))


# --- who may --------------------------------------------------------------------------------


@pytest.mark.parametrize("role", ["clinician", "therapist"])
def test_clinical_roles_get_the_403_page_on_every_admin_page_and_form(
    site: Site, role: str
) -> None:
    client = site.clients[role]
    target = site.admin.id
    for path in (*PAGES, f"/admin/users/{target}", "/admin/export/cohort.csv"):
        response = client.get(path, follow_redirects=False)
        assert response.status_code == 403, path
        assert "You do not have access to this page" in response.text
        assert "Traceback" not in response.text
    for path, data in (
        ("/admin/users/new", new_user_form()),
        (f"/admin/users/{target}", {"name": "Taken Over", "roles": ["clinician"]}),
        (f"/admin/users/{target}/active", {"active": "false"}),
        (f"/admin/users/{target}/password", {"password": NEW_PASSWORD}),
    ):
        response = client.post(path, data=data, follow_redirects=False)
        assert response.status_code == 403, path
    admin = site.user(target)
    assert admin.is_active and admin.name != "Taken Over"


def test_the_pages_send_a_visitor_without_a_session_to_the_login(site: Site) -> None:
    anonymous = site.make_client(site.url)
    for path in PAGES:
        response = anonymous.get(path, follow_redirects=False)
        assert response.status_code == 303
        assert response.headers["location"].startswith("/login?next=")


def test_a_form_post_without_the_csrf_token_is_refused(site: Site) -> None:
    admin = site.clients["admin"]
    admin.headers.pop("X-CSRF-Token")
    form = new_user_form()
    response = admin.post("/admin/users/new", data=form, follow_redirects=False)
    assert response.status_code == 403
    assert "did not come from chamberlab" in response.text
    response = admin.post(
        "/admin/users/new", data={**form, "csrf_token": "forged"}, follow_redirects=False
    )
    assert response.status_code == 403
    assert not site.can_log_in(str(form["email"]), TEST_PASSWORD)


def test_an_absent_user_is_the_404_page(site: Site) -> None:
    response = site.clients["admin"].get("/admin/users/999999")
    assert response.status_code == 404
    assert "user 999999 not found" in response.text


# --- users ----------------------------------------------------------------------------------


def test_a_user_made_through_the_form_holds_clinical_roles_once_a_clinician_confirms(
    site: Site,
) -> None:
    email = f"made-{uuid.uuid4().hex[:8]}@clinic.test"
    user_id = create_through_form(
        site, email=email.upper(), roles=["clinician", "therapist", "admin"], name="Dr Made"
    )
    page = site.clients["admin"].get(f"/admin/users/{user_id}?done=created").text
    assert "The user was created" in page and "must change the initial password" in page
    assert "waiting for a clinician's confirmation: clinician, therapist" in html.unescape(page)
    assert site.can_log_in(email, TEST_PASSWORD)
    made = site.user(user_id)
    assert made.email == email and made.roles == {Role.ADMIN}
    assert made.proposed_roles == {Role.CLINICIAN, Role.THERAPIST}
    assert made.password_must_change
    listing = site.clients["admin"].get("/admin/users").text
    assert "Dr Made" in listing and email in listing
    clinician = site.clients["clinician"]
    account = clinician.get("/account").text
    assert "Dr Made" in account and "Clinical roles to confirm" in account
    confirmed = post_form(
        clinician, "/account", f"/account/role-proposals/{user_id}", {"decision": "confirm"}
    )
    assert confirmed.status_code == 303
    assert site.user(user_id).roles == {Role.ADMIN, Role.CLINICIAN, Role.THERAPIST}
    assert "Dr Made" not in clinician.get("/account").text


def test_the_new_user_form_names_each_problem_and_keeps_the_values(site: Site) -> None:
    admin = site.clients["admin"]
    bad = new_user_form(
        name="Kept Name", email="not-an-address", roles=[], password="short", password_repeat="x"
    )
    response = post_form(admin, "/admin/users/new", "/admin/users/new", bad)
    assert response.status_code == 422
    assert "Enter an e-mail address" in form_error(response.text, "email")
    assert "At least 12 characters" in form_error(response.text, "password")
    assert form_error(response.text, "password_repeat") == "The two passwords differ."
    assert form_error(response.text, "roles") == "Choose at least one role."
    assert 'value="Kept Name"' in response.text and 'value="not-an-address"' in response.text
    assert 'role="alert"' in response.text
    assert "short" not in re.findall(r'type="password"[^>]*value="([^"]*)"', response.text)


def test_a_taken_email_is_refused_on_its_field(site: Site) -> None:
    taken = site.user(site.admin.id).email
    response = post_form(
        site.clients["admin"], "/admin/users/new", "/admin/users/new", new_user_form(email=taken)
    )
    assert response.status_code == 422
    assert "already exists" in form_error(response.text, "email")


def test_deactivating_ends_the_sessions_and_the_logins_until_reactivated(site: Site) -> None:
    user = add_user(site.url, (Role.CLINICIAN,), label="leaver")
    theirs = site.client_for(user)
    assert theirs.get("/api/v1/auth/me").status_code == 200
    edit = f"/admin/users/{user.id}"
    response = post_form(site.clients["admin"], edit, f"{edit}/active", {"active": "false"})
    assert response.status_code == 303
    assert response.headers["location"] == f"{edit}?done=deactivated"
    assert theirs.get("/api/v1/auth/me").status_code == 401
    assert not site.can_log_in(user.email, TEST_PASSWORD)
    assert "deactivated" in site.clients["admin"].get("/admin/users").text
    post_form(site.clients["admin"], edit, f"{edit}/active", {"active": "true"})
    assert site.can_log_in(user.email, TEST_PASSWORD)


def test_roles_and_name_change_through_the_edit_form(site: Site) -> None:
    user = add_user(site.url, (Role.THERAPIST,), label="promoted")
    edit = f"/admin/users/{user.id}"
    form = {"name": "Promoted Person", "roles": ["clinician", "admin"]}
    response = post_form(site.clients["admin"], edit, edit, form)
    assert response.status_code == 303
    changed = site.user(user.id)
    # The admin role at once, the clinical one proposed; the dropped therapist role goes.
    assert changed.roles == {Role.ADMIN} and changed.name == "Promoted Person"
    assert changed.proposed_roles == {Role.CLINICIAN}
    response = post_form(site.clients["admin"], edit, edit, {"name": "Promoted Person"})
    assert response.status_code == 422
    assert form_error(response.text, "roles") == "Choose at least one role."
    assert site.user(user.id).roles == {Role.ADMIN}


def test_a_password_reset_ends_every_session_and_sets_the_new_password(site: Site) -> None:
    user = add_user(site.url, (Role.THERAPIST,), label="forgetful")
    sessions = [site.client_for(user), site.client_for(user)]
    edit = f"/admin/users/{user.id}"
    short = post_form(site.clients["admin"], edit, f"{edit}/password", {"password": "short"})
    assert short.status_code == 422
    assert "At least 12 characters" in form_error(short.text, "password")
    common = {"password": "password123456", "password_repeat": "password123456"}
    weak = post_form(site.clients["admin"], edit, f"{edit}/password", common)
    assert "too common or too easy to guess" in form_error(weak.text, "password")
    form = {"password": NEW_PASSWORD, "password_repeat": NEW_PASSWORD}
    response = post_form(site.clients["admin"], edit, f"{edit}/password", form)
    assert response.status_code == 303
    assert all(client.get("/api/v1/auth/me").status_code == 401 for client in sessions)
    assert not site.can_log_in(user.email, TEST_PASSWORD)
    assert site.can_log_in(user.email, NEW_PASSWORD)
    assert site.user(user.id).password_must_change
    notice = site.clients["admin"].get(response.headers["location"]).text
    assert "every session of this user has ended" in notice
    assert "must change the new one at their next log-in" in notice


def test_an_admin_cannot_lock_themselves_out_but_may_rename_themselves(site: Site) -> None:
    admin = site.clients["admin"]
    me = f"/admin/users/{site.admin.id}"
    page = admin.get(me).text
    assert "This is your own account" in page
    response = post_form(admin, me, f"{me}/active", {"active": "false"})
    assert response.status_code == 422
    assert "You cannot deactivate yourself" in response.text
    response = post_form(admin, me, me, {"name": "Still Admin", "roles": ["clinician"]})
    assert response.status_code == 422
    assert "change your own roles" in response.text
    assert site.user(site.admin.id).roles == {Role.ADMIN} and site.user(site.admin.id).is_active
    response = post_form(admin, me, me, {"name": "Renamed Admin", "roles": ["admin"]})
    assert response.status_code == 303
    assert site.user(site.admin.id).name == "Renamed Admin"
    assert admin.get("/admin/users").status_code == 200


def test_names_are_escaped_on_the_user_pages(site: Site) -> None:
    user_id = create_through_form(site, name=SCRIPT)
    for path in ("/admin/users", f"/admin/users/{user_id}"):
        text = site.clients["admin"].get(path).text
        assert SCRIPT not in text
        assert html.escape(SCRIPT, quote=False) in text


# --- audit log ------------------------------------------------------------------------------


def audit_rows(page: str) -> list[str]:
    body = page.split("<tbody>", 1)[1].split("</tbody>", 1)[0] if "<tbody>" in page else ""
    return re.findall(r"<tr>(.*?)</tr>", body, flags=re.S)


def test_the_audit_log_filters_by_patient_user_action_and_day(site: Site) -> None:
    clinician = site.users["clinician"]
    first = new_patient(site.url, clinician, name="Ada Lovelace")
    second = new_patient(site.url, clinician, name="Grace Hopper")
    site.clients["clinician"].get(f"/api/v1/patients/{first.id}")
    admin = site.clients["admin"]

    by_code = admin.get("/admin/audit", params={"patient": first.study_code.lower()}).text
    rows = audit_rows(by_code)
    assert len(rows) == 2  # created, then viewed
    assert all(first.study_code in row for row in rows)
    assert second.study_code not in by_code
    assert "view" in rows[0] and "create" in rows[1]  # newest first

    by_id = audit_rows(admin.get("/admin/audit", params={"patient": str(second.id)}).text)
    assert len(by_id) == 1 and second.study_code in by_id[0]

    views = audit_rows(
        admin.get("/admin/audit", params={"user": clinician.id, "action": "view"}).text
    )
    assert len(views) == 1 and first.study_code in views[0]

    tomorrow = (utcnow() + timedelta(days=2)).date().isoformat()
    later = admin.get("/admin/audit", params={"patient": first.study_code, "since": tomorrow})
    assert audit_rows(later.text) == [] and "No events match" in later.text
    today = utcnow().date().isoformat()
    same_day = admin.get(
        "/admin/audit", params={"patient": first.study_code, "since": today, "until": today}
    )
    assert len(audit_rows(same_day.text)) == 2


def test_the_audit_log_redacts_names_for_admins_and_escapes_what_it_shows(site: Site) -> None:
    clinician = site.users["clinician"]
    patient = new_patient(site.url, clinician, name=SCRIPT)
    params = {"patient": patient.study_code}
    page = site.clients["admin"].get("/admin/audit", params=params).text
    assert SCRIPT not in page and html.escape(SCRIPT) not in page
    assert "[redacted]" in page
    both = add_user(site.url, (Role.ADMIN, Role.CLINICIAN), label="admin-clinician")
    page = site.client_for(both).get("/admin/audit", params=params).text
    assert SCRIPT not in page
    assert html.escape(SCRIPT, quote=False) in page


def test_the_audit_log_explains_an_unusable_filter(site: Site) -> None:
    response = site.clients["admin"].get(
        "/admin/audit",
        params={"patient": "P-NOSUCHONE", "since": "2026-05-02", "until": "2026-05-01"},
    )
    assert response.status_code == 422
    assert form_error(response.text, "patient") == "No patient has this study code."
    assert form_error(response.text, "until") == "The last day is before the first day."


def test_the_audit_log_pages_newest_first(site: Site) -> None:
    user = add_user(site.url, (Role.THERAPIST,), label="busy")
    with session_factory(site.url)() as session:
        for i in range(60):
            entity = f"n{i:03d}"
            session.add(
                AuditEvent(actor_id=user.id, action="view", entity_type="trend", entity_id=entity)
            )
        session.commit()
    entity = re.compile(r"trend (n\d{3})")
    first = site.clients["admin"].get("/admin/audit", params={"user": user.id}).text
    assert "Events 1–50 of 60" in first and "Older →" in first
    second = site.clients["admin"].get("/admin/audit", params={"user": user.id, "page": 2}).text
    assert "← Newer" in second
    shown = [entity.search(row).group(1) for row in audit_rows(first) + audit_rows(second)]
    assert shown == [f"n{i:03d}" for i in reversed(range(60))]


# --- cohort export --------------------------------------------------------------------------


def test_the_export_page_lists_every_column_and_says_it_is_pseudonymous(site: Site) -> None:
    page = site.clients["admin"].get("/admin/export").text
    assert "The CSV is pseudonymous" in page
    for name in HEADER:  # each hold's columns are listed once, as cycleN_…
        assert f"<code>{re.sub(r'^cycle[0-9]+_', 'cycleN_', name)}</code>" in page
    assert 'href="/api/v1/exports/data-dictionary.csv"' in page


def test_the_export_form_hands_over_to_the_audited_csv(site: Site) -> None:
    clinician = site.users["clinician"]
    patient = new_patient(site.url, clinician, diagnosis=f"lipedema {uuid.uuid4().hex[:6]}")
    admin = site.clients["admin"]
    form = {"visit_from": "2026-01-01", "visit_to": "", "diagnosis": patient.diagnosis}
    response = admin.get("/admin/export/cohort.csv", params=form, follow_redirects=False)
    assert response.status_code == 303
    location = response.headers["location"]
    assert location.startswith("/api/v1/exports/cohort.csv?") and "visit_to" not in location
    download = admin.get(location)
    assert download.status_code == 200
    assert "attachment" in download.headers["content-disposition"]
    assert next(csv.reader(io.StringIO(download.text))) == list(HEADER)
    with session_factory(site.url)() as session:
        event = session.scalars(
            select(AuditEvent).where(
                AuditEvent.actor_id == site.admin.id, AuditEvent.action == "export"
            )
        ).one()
    assert patient.diagnosis in event.detail


def test_the_export_form_explains_unusable_filters(site: Site) -> None:
    response = site.clients["admin"].get(
        "/admin/export/cohort.csv",
        params={"visit_from": "2026-02-01", "visit_to": "2026-01-01", "diagnosis": "nonsense"},
    )
    assert response.status_code == 422
    assert form_error(response.text, "visit_to") == "The last day is before the first day."
    assert form_error(response.text, "diagnosis") == "Choose a diagnosis from the list."
