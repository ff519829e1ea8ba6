"""The patient list, the patient page with its trend charts, and the patient forms."""

from __future__ import annotations

import html
import json
import re
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event, select

from app.audit.models import AuditEvent
from app.audit.service import audit_query
from app.core.db import get_engine, session_factory, utcnow
from app.identity.models import User
from app.identity.roles import Role
from app.jobs.models import RunStatus
from app.patients.models import Patient
from app.visits.models import Visit
from tests.service.accounts import add_user, log_in
from tests.service.records import add_analysed_recording, new_patient, new_visit

ABSENT_ID = "2147483000"
CSRF_FIELD = re.compile(r'name="csrf_token" value="([0-9a-f]{64})"')
FIGURE = re.compile(r'<script type="application/json" id="fig-trend-(mu|k)">(.*?)</script>')
EVIL = "<script>alert(1)</script>"


@dataclass
class Clinic:
    """A user of each role, each with their own logged-in client, on one database."""

    database_url: str
    users: dict[str, User]
    clients: dict[str, TestClient]

    def client(self, role: str = "clinician") -> TestClient:
        return self.clients[role]


@pytest.fixture
def clinic(postgres_url: str, make_client: Callable[..., TestClient]) -> Clinic:
    users, clients = {}, {}
    for role in (Role.CLINICIAN, Role.THERAPIST, Role.ADMIN):
        users[role.value] = add_user(postgres_url, (role,), label=f"pages-{role.value}")
        clients[role.value] = make_client(postgres_url)
        log_in(clients[role.value], users[role.value].email)
    return Clinic(postgres_url, users, clients)


def measured_patient(clinic: Clinic, *, visits: int = 3, **fields: object) -> tuple[Patient, list]:
    """A patient (left leg affected) with ``visits`` visits, both legs analysed at each."""
    author = clinic.users["clinician"]
    patient = new_patient(clinic.database_url, author, **fields)
    made = []
    for number in range(visits):
        visit = new_visit(
            clinic.database_url,
            patient,
            author,
            visit_at=datetime(2026, 1, 5, 9, 0, tzinfo=UTC) + timedelta(days=28 * number),
            ipc_chambers=4,
            ipc_pressures_mmhg=[60, 50, 40, 30],
            bandaging=f"layer {number}",
        )
        add_analysed_recording(
            clinic.database_url, visit, limb="left", affected=True,
            mu_kpa=8.0 + 2.0 * number, k_m2=4e-13 / (2**number),
        )  # fmt: skip
        add_analysed_recording(
            clinic.database_url, visit, limb="right", affected=False, mu_kpa=14.0, k_m2=4e-14
        )
        made.append(visit)
    return patient, made


def form_token(client: TestClient, path: str) -> str:
    match = CSRF_FIELD.search(client.get(path).text)
    assert match, f"{path} carries no CSRF field"
    return match.group(1)


def post_form(client: TestClient, path: str, data: dict[str, str], *, form_path: str | None = None):
    """Post like a browser: the token from the form's hidden field, no CSRF header."""
    token = form_token(client, form_path or path)
    saved = client.headers.pop("X-CSRF-Token", None)
    try:
        return client.post(path, data={**data, "csrf_token": token}, follow_redirects=False)
    finally:
        if saved is not None:
            client.headers["X-CSRF-Token"] = saved


def post_without_token(client: TestClient, path: str, data: dict[str, str]):
    saved = client.headers.pop("X-CSRF-Token", None)
    try:
        return client.post(path, data=data, follow_redirects=False)
    finally:
        if saved is not None:
            client.headers["X-CSRF-Token"] = saved


def audit_rows(database_url: str, actor: User, patient_id: int) -> list[AuditEvent]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent).where(
            AuditEvent.actor_id == actor.id, AuditEvent.patient_id == patient_id
        )
        return list(session.scalars(query))


@contextmanager
def counted_statements(database_url: str) -> Iterator[list[str]]:
    """Every SQL statement sent to the database while the block runs (executemany = one)."""
    statements: list[str] = []
    engine = get_engine(database_url)

    def record(_conn, _cursor, statement, _parameters, _context, _executemany) -> None:
        statements.append(statement)

    event.listen(engine, "before_cursor_execute", record)
    try:
        yield statements
    finally:
        event.remove(engine, "before_cursor_execute", record)


def figures(page_text: str) -> dict[str, dict]:
    return {name: json.loads(body) for name, body in FIGURE.findall(page_text)}


def role_of(figure: dict, role: str) -> list[dict]:
    return [trace for trace in figure["data"] if trace.get("meta", {}).get("role") == role]


# --- the list ---


def test_the_list_shows_the_affected_legs_latest_numbers_with_arrows(clinic: Clinic) -> None:
    tag = uuid.uuid4().hex[:8]
    patient, _ = measured_patient(clinic, name=f"List {tag}")
    page = clinic.client("therapist").get("/patients", params={"q": f"list {tag}"})
    assert page.status_code == 200
    row = re.search(rf'<tr>\s*<td><a href="/patients/{patient.id}">.*?</tr>', page.text, re.S)
    assert row, "the patient's row is missing"
    text = html.unescape(row.group(0))
    assert f"List {tag}" in text
    assert "12.0 kPa" in text  # the latest affected-leg μ, not the unaffected leg's 14.0
    assert "1.00 × 10⁻¹³ m²" in text
    assert "2026-03-02" in text  # the last visit
    assert "trend-arrow-up" in text and "trend-arrow-down" in text
    assert 'data-limb="left"' in text
    assert ">New patient<" not in page.text  # therapists do not create patients
    assert ">New patient<" in clinic.client().get("/patients").text


def test_admins_search_by_study_code_only_and_see_no_names_or_numbers(clinic: Clinic) -> None:
    tag = uuid.uuid4().hex[:8]
    patient, _ = measured_patient(clinic, name=f"Hidden {tag}")
    admin = clinic.client("admin")
    assert not re.search(r"(?<!\d)0 patients", admin.get("/patients").text)  # admins see the list
    by_name = admin.get("/patients", params={"q": f"Hidden {tag}"})
    assert by_name.status_code == 200 and "No patients" in by_name.text
    by_code = admin.get("/patients", params={"q": patient.study_code})
    assert f'href="/patients/{patient.id}"' in by_code.text
    assert f"Hidden {tag}" not in by_code.text
    assert "kPa" not in by_code.text


def test_pages_of_fifty_with_page_links_and_the_total(clinic: Clinic) -> None:
    tag = uuid.uuid4().hex[:8]
    for number in range(53):
        new_patient(clinic.database_url, clinic.users["clinician"], name=f"Pager {tag} {number}")
    client = clinic.client()
    first = client.get("/patients", params={"q": f"pager {tag}"})
    assert "53 patients" in first.text and "showing 1–50" in first.text
    assert first.text.count('<td><a href="/patients/') == 50
    assert f"/patients?page=2&amp;q=pager%20{tag}" in first.text
    second = client.get("/patients", params={"q": f"pager {tag}", "page": 2})
    assert second.text.count('<td><a href="/patients/') == 3
    assert "showing 51–53" in second.text
    assert client.get("/patients", params={"page": 0}).status_code == 422


def test_the_list_page_costs_the_same_queries_for_one_or_fifty_patients(clinic: Clinic) -> None:
    client = clinic.client()
    counts = {}
    for size in (1, 6):
        tag = uuid.uuid4().hex[:8]
        for _ in range(size):
            measured_patient(clinic, visits=2, name=f"Count {tag}")
        client.get("/patients", params={"q": f"count {tag}"})  # warm
        with counted_statements(clinic.database_url) as statements:
            page = client.get("/patients", params={"q": f"count {tag}"})
        assert page.text.count('<td><a href="/patients/') == size
        counts[size] = len(statements)
    assert counts[1] == counts[6], counts


def test_listing_patients_is_audited_in_one_row_naming_each_patient_shown(clinic: Clinic) -> None:
    tag = uuid.uuid4().hex[:8]
    shown = [measured_patient(clinic, visits=1, name=f"Audit {tag}")[0] for _ in range(3)]
    reader = clinic.users["clinician"]
    started = utcnow()
    page = clinic.client().get("/patients", params={"q": f"audit {tag}"})
    assert page.text.count('<td><a href="/patients/') == 3
    with session_factory(clinic.database_url)() as session:
        views = list(
            session.scalars(
                select(AuditEvent).where(
                    AuditEvent.actor_id == reader.id,
                    AuditEvent.occurred_at >= started,
                    AuditEvent.entity_type == "patient",
                )
            )
        )
        found = {
            patient.id: list(
                session.scalars(
                    audit_query(actor_id=reader.id, patient_id=patient.id, since=started)
                )
            )
            for patient in shown
        }
    in_order = sorted(shown, key=lambda patient: patient.study_code)
    assert [(v.action, v.entity_id, v.patient_id, v.detail) for v in views] == [
        ("view", None, None, "list of 3 patients shown: " + " ".join(f"#{p.id}" for p in in_order))
    ]
    assert {pid: [e.id for e in events] for pid, events in found.items()} == {
        patient.id: [views[0].id] for patient in shown
    }


# --- the patient page ---


def test_the_patient_page_draws_both_trends_with_intervals_baselines_and_treatment(
    clinic: Clinic,
) -> None:
    patient, visits = measured_patient(clinic)
    page = clinic.client("therapist").get(f"/patients/{patient.id}")
    assert page.status_code == 200
    drawn = figures(page.text)
    assert set(drawn) == {"mu", "k"}
    for figure in drawn.values():
        measured = role_of(figure, "measurement")
        assert {t["name"] for t in measured} == {"left leg (affected)", "right leg (unaffected)"}
        assert all(len(t["x"]) == 3 and len(t["error_y"]["array"]) == 3 for t in measured)
        assert len(role_of(figure, "baseline")) == 2
        (bands,) = role_of(figure, "treatment")
        # Two periods (visit 1 → 2, visit 2 → 3), each with that visit's treatment.
        assert len(bands["x"]) == 2
        assert "Bandaging: layer 1" in bands["hovertext"][0]
        assert "Bandaging: layer 2" in bands["hovertext"][1]
        assert "60/50/40/30 mmHg" in bands["hovertext"][0]
        assert figure["layout"]["xaxis"]["title"]["text"] == "Visit date"
    assert drawn["k"]["layout"]["yaxis2"]["type"] == "log"
    assert "(m², log scale)" in drawn["k"]["layout"]["yaxis2"]["title"]["text"]
    assert "(kPa)" in drawn["mu"]["layout"]["yaxis2"]["title"]["text"]
    left_mu = next(t for t in role_of(drawn["mu"], "measurement") if "left" in t["name"])
    assert left_mu["y"] == [8.0, 10.0, 12.0]
    text = html.unescape(page.text)
    assert "μ 4.0 kPa higher than baseline, beyond the measurement uncertainty" in text
    assert "k 75 % lower than baseline, beyond the measurement uncertainty" in text
    assert "μ 0.0 kPa from baseline, within the measurement uncertainty" in text
    assert "Affected ÷ unaffected leg" in text
    for visit in visits:
        assert f'href="/visits/{visit.id}"' in page.text
    assert page.text.count('href="/recordings/') == 6
    assert text.count("analysed") >= 6


def test_a_failed_analysis_shows_in_the_timeline(clinic: Clinic) -> None:
    patient = new_patient(clinic.database_url, clinic.users["clinician"])
    visit = new_visit(clinic.database_url, patient, clinic.users["clinician"])
    add_analysed_recording(
        clinic.database_url, visit, limb="left", affected=True, mu_kpa=9.0, k_m2=None,
        status=RunStatus.FAILED.value,
    )  # fmt: skip
    page = clinic.client().get(f"/patients/{patient.id}")
    assert "analysis failed" in page.text
    assert "No analysed recordings yet" in page.text
    assert 'data-figure="fig-trend-mu"' not in page.text


def test_names_and_treatment_text_are_escaped_in_the_page_and_the_chart_json(
    clinic: Clinic,
) -> None:
    patient, visits = measured_patient(clinic, name=EVIL, notes=EVIL)
    with session_factory(clinic.database_url)() as session:
        visit = session.get(Visit, visits[-1].id)
        visit.bandaging = "</script>" + EVIL
        visit.ipc_mode = "&<b>bold</b>"
        session.commit()
    page = clinic.client().get(f"/patients/{patient.id}")
    assert EVIL not in page.text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page.text
    blocks = re.findall(r'<script type="application/json"[^>]*>(.*?)</script>', page.text, re.S)
    assert len(blocks) == 3  # μ, k and the affected ÷ unaffected ratio
    for block in blocks:
        assert "<" not in block and ">" not in block
    bands = role_of(figures(page.text)["mu"], "treatment")[0]
    # Plotly renders a few tags in hover labels: entered text reaches it HTML-escaped.
    assert "Bandaging: &lt;/script&gt;&lt;script&gt;" in bands["hovertext"][-1]
    assert "IPC: &amp;&lt;b&gt;bold&lt;/b&gt;" in bands["hovertext"][-1]


def test_admins_get_the_pseudonymous_patient_page(clinic: Clinic) -> None:
    patient, visits = measured_patient(clinic, name="Admin Cannot See", notes="private note")
    page = clinic.client("admin").get(f"/patients/{patient.id}")
    assert page.status_code == 200
    assert patient.study_code in page.text
    for hidden in ("Admin Cannot See", "private note", "fig-trend", "/recordings/", "kPa"):
        assert hidden not in page.text, hidden
    assert all(f'href="/visits/{visit.id}"' in page.text for visit in visits)
    assert ">New visit<" not in page.text and ">Edit patient<" not in page.text


def test_the_patient_page_audits_the_patient_its_visits_trend_and_recordings(
    clinic: Clinic,
) -> None:
    patient, _ = measured_patient(clinic)
    clinic.client("therapist").get(f"/patients/{patient.id}")
    rows = audit_rows(clinic.database_url, clinic.users["therapist"], patient.id)
    assert {(r.action, r.entity_type) for r in rows} == {
        ("view", "patient"),
        ("view", "visit"),
        ("view", "trend"),
        ("view", "recording"),
    }


def test_absent_patients_are_a_friendly_404_and_bad_ids_a_422(clinic: Clinic) -> None:
    client = clinic.client()
    for path in (f"/patients/{ABSENT_ID}", f"/patients/{ABSENT_ID}/edit"):
        page = client.get(path)
        assert page.status_code == 404, path
        assert "Page not found" in page.text and "Traceback" not in page.text
    assert client.get("/patients/not-a-number").status_code == 422


def test_the_patient_page_costs_the_same_queries_for_three_or_nine_visits(
    clinic: Clinic,
) -> None:
    client = clinic.client()
    counts = {}
    for visits in (3, 9):
        patient, _ = measured_patient(clinic, visits=visits)
        client.get(f"/patients/{patient.id}")
        with counted_statements(clinic.database_url) as statements:
            assert client.get(f"/patients/{patient.id}").status_code == 200
        counts[visits] = len(statements)
    assert counts[3] == counts[9], counts


# --- the forms ---


PATIENT_FORM = {
    "name": "Form Patient",
    "date_of_birth": "1970-02-03",
    "hospital_number": "",
    "study_code": "",
    "sex": "female",
    "diagnosis": "secondary lymphedema",
    "stage": "II",
    "affected_side": "right",
    "notes": "",
}


def test_a_clinician_creates_a_patient_through_the_form(clinic: Clinic) -> None:
    name = f"Form {uuid.uuid4().hex[:8]}"
    client = clinic.client()
    answer = post_form(client, "/patients/new", {**PATIENT_FORM, "name": name})
    assert answer.status_code == 303
    patient_id = int(answer.headers["location"].rsplit("/", 1)[1])
    with session_factory(clinic.database_url)() as session:
        patient = session.get(Patient, patient_id)
        assert (patient.name, patient.affected_side, patient.hospital_number) == (
            name,
            "right",
            None,
        )
        assert patient.study_code.startswith("P-")
    rows = audit_rows(clinic.database_url, clinic.users["clinician"], patient_id)
    assert [r.action for r in rows] == ["create"]
    assert name in client.get(f"/patients/{patient_id}").text


def test_the_patient_form_says_what_is_wrong_and_keeps_what_was_typed(clinic: Clinic) -> None:
    client = clinic.client()
    data = {**PATIENT_FORM, "name": "  ", "date_of_birth": "1850-01-01", "stage": "", "notes": EVIL}
    answer = post_form(client, "/patients/new", data)
    assert answer.status_code == 422
    text = answer.text
    assert re.search(r'id="e-name"[^>]*>Required\.<', text)
    assert re.search(r'id="e-date_of_birth"[^>]*>Date of birth must lie between 1900', text)
    assert re.search(r'id="e-stage"[^>]*>Required\.<', text)
    assert 'role="alert"' in text
    assert 'value="secondary lymphedema"' in text
    assert EVIL not in text and "&lt;script&gt;" in text


def test_a_taken_study_code_is_refused_with_words(clinic: Clinic) -> None:
    taken = new_patient(clinic.database_url, clinic.users["clinician"])
    answer = post_form(
        clinic.client(), "/patients/new", {**PATIENT_FORM, "study_code": taken.study_code}
    )
    assert answer.status_code == 409
    assert "another patient already has this study code" in answer.text


def test_a_clinician_edits_a_patient_and_the_change_is_audited(clinic: Clinic) -> None:
    patient = new_patient(clinic.database_url, clinic.users["clinician"])
    client = clinic.client()
    form = client.get(f"/patients/{patient.id}/edit")
    assert form.status_code == 200 and 'value="Erika Mustermann"' in form.text
    data = {
        **PATIENT_FORM,
        "study_code": patient.study_code,
        "name": "Erika Changed",
        "stage": "III",
        "date_of_birth": "",
    }
    answer = post_form(client, f"/patients/{patient.id}/edit", data)
    assert answer.status_code == 303
    with session_factory(clinic.database_url)() as session:
        changed = session.get(Patient, patient.id)
        assert (changed.name, changed.stage, changed.date_of_birth) == (
            "Erika Changed",
            "III",
            None,
        )
    update = [r for r in audit_rows(clinic.database_url, clinic.users["clinician"], patient.id)
              if r.action == "update"]  # fmt: skip
    assert len(update) == 1
    blank = post_form(client, f"/patients/{patient.id}/edit", {**data, "study_code": ""})
    assert blank.status_code == 422 and re.search(r'id="e-study_code"[^>]*>Required', blank.text)


@pytest.mark.parametrize("role", ["therapist", "admin"])
def test_only_clinicians_create_or_edit_patients(clinic: Clinic, role: str) -> None:
    patient = new_patient(clinic.database_url, clinic.users["clinician"])
    client = clinic.client(role)
    for path in ("/patients/new", f"/patients/{patient.id}/edit"):
        page = client.get(path)
        assert page.status_code == 403, path
        assert "You do not have access to this page" in page.text
        assert client.post(path, data=PATIENT_FORM).status_code == 403


def test_patient_forms_without_the_csrf_token_are_refused(clinic: Clinic) -> None:
    patient = new_patient(clinic.database_url, clinic.users["clinician"])
    client = clinic.client()
    for path in ("/patients/new", f"/patients/{patient.id}/edit"):
        refused = post_without_token(
            client, path, {**PATIENT_FORM, "study_code": patient.study_code}
        )
        assert refused.status_code == 403, path
    with session_factory(clinic.database_url)() as session:
        assert session.get(Patient, patient.id).name == "Erika Mustermann"


def test_pages_need_a_login(make_client: Callable[..., TestClient], postgres_url: str) -> None:
    anonymous = make_client(postgres_url)
    answer = anonymous.get("/patients", follow_redirects=False)
    assert answer.status_code == 303
    assert answer.headers["location"].startswith("/login?next=")


def exact_dates(visits: list[Visit]) -> list[str]:
    """Every way a page prints a visit's moment: its date, in the visit's own time zone."""
    return [visit.visit_at.strftime("%Y-%m-%d") for visit in visits]


def test_the_pseudonymous_view_shows_days_since_the_first_visit_never_a_date(
    clinic: Clinic,
) -> None:
    patient, visits = measured_patient(clinic, name="Dated Patient")
    clinician = clinic.client("clinician")
    admin = clinic.client("admin")
    pages = [
        "/patients",
        f"/patients?q={patient.study_code}",
        f"/patients/{patient.id}",
        *(f"/visits/{visit.id}" for visit in visits),
        "/admin/audit",
        f"/admin/audit?patient_id={patient.id}",
        "/admin/export",
        "/admin/users",
    ]
    for path in pages:
        page = admin.get(path)
        assert page.status_code == 200, path
        for date in exact_dates(visits):
            assert date not in page.text, (path, date)
    patient_page = html.unescape(admin.get(f"/patients/{patient.id}").text)
    for days in (0, 28, 56):
        assert f"day {days} since the first visit" in patient_page
    visit_page = html.unescape(admin.get(f"/visits/{visits[2].id}").text)
    assert "Visit day 56 since the first visit" in visit_page
    # The clinician still sees the dates.
    assert exact_dates(visits)[0] in clinician.get(f"/patients/{patient.id}").text


def test_the_error_list_names_each_field_and_required_fields_are_marked(clinic: Clinic) -> None:
    patient = new_patient(clinic.database_url, clinic.users["clinician"])
    client = clinic.client()
    blank = dict.fromkeys(("name", "diagnosis", "stage", "affected_side", "sex"), "")
    answer = post_form(
        client, f"/patients/{patient.id}/edit", {**PATIENT_FORM, **blank, "study_code": ""}
    )
    assert answer.status_code == 422
    alert = re.search(
        r'<div class="notice notice-error" role="alert">(.*?)</div>', answer.text, re.S
    )
    assert alert, "no error list"
    items = [
        " ".join(re.sub(r"<[^>]+>", "", li).split())
        for li in re.findall(r"<li>(.*?)</li>", alert.group(1), re.S)
    ]
    assert items == [
        "Study code: Required.",
        "Name: Required.",
        "Sex: Required.",
        "Diagnosis: Required.",
        "ISL stage: Required.",
        "Affected side: Required.",
    ]
    assert 'href="#f-name"' in alert.group(1)
    form = client.get("/patients/new").text
    # Each attribute stands apart: "required" ran into the next one ("requiredmaxlength=").
    assert not re.search(r"required[a-z]", form)
    assert re.search(r'<input id="f-name" [^>]*\brequired maxlength="200"', form)
    assert '<label for="f-name" class="required">Name</label>' in form
    assert '<label for="f-hospital_number">Hospital number</label>' in form
