"""The admin pages in a real browser: cohort download, a new user's first log-in, the audit log."""

from __future__ import annotations

import csv
import io
import re
import sqlite3
import time
import uuid
from pathlib import Path

from sqlalchemy import select

from app.core.db import session_factory
from app.identity.models import User
from app.identity.roles import Role
from tests.browser.conftest import LiveServer, log_in, screenshot
from tests.service.records import new_patient

TABLET = {"width": 768, "height": 1024}
SETTLE_TIMEOUT_S = 120

# Written here in SQL of its own, not with the export's query: one row per recording, its
# newest succeeded run.
LATEST_RUNS_SQL = """
SELECT run.id, patient.study_code
FROM analysis_run AS run
JOIN recording ON recording.id = run.recording_id
JOIN visit ON visit.id = recording.visit_id
JOIN patient ON patient.id = visit.patient_id
WHERE run.status = 'succeeded'
  AND run.id = (SELECT max(other.id) FROM analysis_run AS other
                WHERE other.recording_id = run.recording_id AND other.status = 'succeeded')
"""
PENDING_SQL = "SELECT count(*) FROM analysis_run WHERE status IN ('queued', 'running')"


def database_file(live_server: LiveServer) -> Path:
    return Path(live_server.database_url.removeprefix("sqlite:///"))


def query(live_server: LiveServer, sql: str) -> list[tuple]:
    with sqlite3.connect(database_file(live_server)) as connection:
        return connection.execute(sql).fetchall()


def wait_for_analyses(live_server: LiveServer) -> None:
    """The demo's analyses run in the server after its start; the export must not race them."""
    deadline = time.monotonic() + SETTLE_TIMEOUT_S
    while query(live_server, PENDING_SQL)[0][0] and time.monotonic() < deadline:
        time.sleep(0.5)
    assert query(live_server, PENDING_SQL)[0][0] == 0, "analyses still pending"


def demo_user(live_server: LiveServer, role: Role) -> User:
    with session_factory(live_server.database_url)() as session:
        users = session.scalars(select(User).where(User.email.like("%@demo.chamberlab"))).all()
        return next(user for user in users if role in user.roles)


def test_the_cohort_csv_downloaded_from_the_export_page_matches_the_database(
    page, live_server: LiveServer
) -> None:
    # Chromium reports a navigation that turns into a download as an aborted request.
    page.expected_problems = ("request failed: " + live_server.base_url + "/api/v1/exports/",)
    wait_for_analyses(live_server)
    log_in(page, "admin")
    page.goto("/admin/export")
    assert page.get_by_text("The CSV is pseudonymous").is_visible()
    screenshot(page, "admin-export-1280")
    with page.expect_download() as download_info:
        page.get_by_role("button", name="Download cohort.csv").click()
    download = download_info.value
    assert download.suggested_filename == "cohort.csv"
    text = Path(download.path()).read_text(encoding="utf-8")
    rows = list(csv.DictReader(io.StringIO(text)))
    expected = sorted((str(run_id), code) for run_id, code in query(live_server, LATEST_RUNS_SQL))
    assert expected, "the demo clinic has succeeded analyses"
    assert sorted((row["analysis_run_id"], row["study_code"]) for row in rows) == expected
    names = [name for (name,) in query(live_server, "SELECT name FROM patient")]
    assert names and not [name for name in names if name in text]
    exports = query(
        live_server,
        "SELECT count(*) FROM audit_event WHERE action = 'export' AND entity_type = 'cohort'",
    )
    assert exports[0][0] >= 1
    page.set_viewport_size(TABLET)
    page.goto("/admin/export")
    screenshot(page, "admin-export-768")


def test_an_admin_proposes_a_user_a_clinician_confirms_and_they_choose_their_password(
    page,
) -> None:
    email = f"new-{uuid.uuid4().hex[:8]}@clinic.test"
    password = "a long first password"
    own_password = "heron slate meadow 71"
    log_in(page, "admin")
    page.goto("/admin/users")
    screenshot(page, "admin-users-1280")
    page.get_by_role("link", name="New user").click()
    page.get_by_label("Name").fill("Tess Newcomer")
    page.get_by_label("E-mail").fill(email)
    page.get_by_label("Therapist").check()
    page.get_by_label("Initial password").fill(password)
    page.get_by_label("Repeat the password").fill(password)
    screenshot(page, "admin-user-new-1280")
    page.get_by_role("button", name="Create user").click()
    page.get_by_text("The user was created").wait_for()
    assert page.get_by_text("waiting for a clinician's confirmation: therapist").is_visible()
    screenshot(page, "admin-user-edit-1280")
    page.set_viewport_size(TABLET)
    screenshot(page, "admin-user-edit-768")
    page.goto("/admin/users")
    assert page.get_by_role("link", name="Tess Newcomer").is_visible()
    screenshot(page, "admin-users-768")
    page.get_by_role("button", name="Log out").click()
    page.wait_for_url("**/login")
    # A clinician confirms the proposed role on their account page.
    log_in(page, "clinician")
    page.get_by_role("link", name="My account").click()
    page.wait_for_url("**/account")
    screenshot(page, "account-confirm-768")
    page.get_by_role("button", name="Confirm Tess Newcomer").click()
    page.get_by_text("The roles were confirmed").wait_for()
    page.get_by_role("button", name="Log out").click()
    page.wait_for_url("**/login")
    # The new user's first log-in asks for a password of their own before anything else.
    page.get_by_label("E-mail").fill(email)
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Log in").click()
    page.wait_for_url("**/account?next=**")
    assert "set by an administrator" in page.get_by_role("alert").inner_text()
    page.goto("/patients")
    page.wait_for_url("**/account?next=**")
    page.get_by_label("Current password").fill(password)
    page.get_by_label("New password", exact=True).fill(own_password)
    page.get_by_label("Repeat the new password").fill(own_password)
    page.get_by_role("button", name="Change password").click()
    page.wait_for_url("**/patients**")
    assert "Tess Newcomer" in page.locator(".who").inner_text()
    assert "therapist" in page.locator(".who").inner_text()


def test_the_audit_log_filters_by_patient(page, live_server: LiveServer) -> None:
    clinician = demo_user(live_server, Role.CLINICIAN)
    patient = new_patient(live_server.database_url, clinician, name=f"Audit {uuid.uuid4().hex[:6]}")
    other = new_patient(live_server.database_url, clinician, name=f"Other {uuid.uuid4().hex[:6]}")
    log_in(page, "admin")
    page.goto("/admin/audit")
    page.get_by_label("Patient").fill(patient.study_code)
    page.get_by_role("button", name="Filter").click()
    page.wait_for_url("**/admin/audit?**")
    rows = page.locator("table.audit tbody tr").all_inner_texts()
    # Created here; the patient list seen at log-in may have logged a view of it too: one
    # row per list view, naming each patient shown by id.
    assert rows and all(
        patient.study_code in row or re.search(rf"#{patient.id}\b", row) for row in rows
    )
    assert "create" in rows[-1]
    assert other.study_code not in page.locator("main").inner_text()
    assert patient.name not in page.content()  # redacted for an admin without a clinical role
    assert "your local time" in page.locator("[data-tz-caption]").inner_text()
    page.goto("/admin/audit")
    screenshot(page, "admin-audit-1280")
    page.set_viewport_size(TABLET)
    screenshot(page, "admin-audit-768")
