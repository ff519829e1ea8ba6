"""The "Plan treatment" page: it starts from the latest visit's regimen, runs the regimens
typed into it on the queue, and its table shows the API's numbers; every field is checked
as the API checks it."""

from __future__ import annotations

import re

from sqlalchemy import func, select, update

from app.jobs.dispatcher import app_dispatcher
from app.main import API_PREFIX
from app.planning.models import TreatmentPlan
from app.web.numbers import format_number
from tests.service.simulations.conftest import SimulationClinic

FORM = {
    "leg": "left",
    "tissue": "standard",
    "model": "linear",
    "mesh": "coarse",
    "r1_name": "sequential",
    "r1_mode": "sequential",
    "r1_pressures_mmhg": "60, 50",
    "r1_widths_mm": "60",
    "r1_inflation_s": "4",
    "r1_hold_s": "10",
    "r1_deflation_s": "4",
    "r1_pause_s": "10",
    "r1_session_min": "2",
    "r2_name": "uniform",
    "r2_mode": "uniform",
    "r2_pressures_mmhg": "50, 50",
    "r2_widths_mm": "60, 60",
    "r2_inflation_s": "4",
    "r2_hold_s": "20",
    "r2_deflation_s": "4",
    "r2_pause_s": "10",
    "r2_session_min": "2",
}


def page_post(analysed: SimulationClinic, data: dict, role: str = "clinician"):
    clinic = analysed.clinic
    return clinic.client.post(
        f"/patients/{clinic.patient.id}/plan",
        data=data,
        headers=clinic.headers(role),
        follow_redirects=False,
    )


def cell(html: str, regimen: str, field: str) -> str:
    row = re.search(rf'<tr data-regimen="{regimen}">(.*?)</tr>', html, re.S)
    assert row, f"no row for {regimen}"
    value = re.search(rf'data-field="{field}">([^<]*)<', row.group(1))
    assert value, f"no {field} for {regimen}"
    return value.group(1).strip()


def test_two_regimens_planned_on_the_page_show_the_apis_numbers(analysed):
    clinic = analysed.clinic
    answer = page_post(analysed, FORM)
    assert answer.status_code == 303, answer.text
    plan_id = int(answer.headers["location"].rsplit("=", 1)[1])
    app_dispatcher(clinic.client.app).wait_idle()
    page = clinic.client.get(answer.headers["location"], headers=clinic.headers("therapist"))
    assert page.status_code == 200
    assert "not a prescription" in page.text
    assert "standard values of analysis run" in page.text
    plan = clinic.client.get(f"{API_PREFIX}/plans/{plan_id}", headers=clinic.headers()).json()
    assert plan["status"] == "succeeded", plan["error"]
    for result in plan["results"]:
        name = result["name"]
        assert cell(page.text, name, "volume_ml_per_session") == format_number(
            result["volume_ml_per_session"]
        )
        assert cell(page.text, name, "peak_pore_pressure_kpa") == format_number(
            result["peak_pore_pressure_kpa"]
        )
        assert cell(page.text, name, "volume_ml_per_cycle") == format_number(
            result["volume_ml_per_cycle"][-1]
        )
    assert 'id="fig-plan"' in page.text
    patient_page = clinic.client.get(f"/patients/{clinic.patient.id}", headers=clinic.headers())
    assert f'href="/patients/{clinic.patient.id}/plan"' in patient_page.text


def test_the_page_names_the_bad_field_and_stores_nothing(analysed):
    clinic = analysed.clinic
    answer = page_post(analysed, {**FORM, "r2_hold_s": "0"})
    assert answer.status_code == 422
    assert (
        'id="e-r2_hold_s" class="field-error" aria-live="polite">regimens.1.hold_s' in answer.text
    )
    listed = clinic.client.get(
        f"{API_PREFIX}/patients/{clinic.patient.id}/plans", headers=clinic.headers()
    )
    assert listed.json() == []


def test_admins_have_no_plan_page(analysed):
    clinic = analysed.clinic
    page = clinic.client.get(f"/patients/{clinic.patient.id}/plan", headers=clinic.headers("admin"))
    assert page.status_code == 403


def test_a_plan_beyond_the_users_quota_is_refused_on_the_page_and_stores_nothing(analysed):
    clinic = analysed.clinic
    quota = clinic.settings.simulations_per_user
    for _ in range(quota):
        assert page_post(analysed, FORM).status_code == 303
    app_dispatcher(clinic.client.app).wait_idle()
    with analysed.context.sessions() as session:  # as if none had finished yet
        session.execute(update(TreatmentPlan).values(status="queued"))
        session.commit()
        before = session.scalar(select(func.count()).select_from(TreatmentPlan))

    answer = page_post(analysed, FORM)
    assert answer.status_code == 429
    assert f"at most {quota} at a time" in answer.text
    assert 'name="r1_pressures_mmhg" type="text"\n         value="60, 50"' in answer.text  # kept
    with analysed.context.sessions() as session:
        assert session.scalar(select(func.count()).select_from(TreatmentPlan)) == before
