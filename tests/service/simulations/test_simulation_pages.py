"""The simulation part of the analysis page: the form for clinicians, both value sets and the
measured-vs-simulated chart once a calibration has run, the progress poll, refusals."""

from __future__ import annotations

import html
import json
import re

import pytest

from app.core.db import session_factory
from app.demo.seed import synthetic_csv
from app.jobs.dispatcher import app_dispatcher
from app.simulations import service as simulations
from app.simulations.job import simulate_run
from app.web.numbers import format_number, format_permeability
from tests.service.simulations.conftest import CHEAP_CALIBRATION, SHORT_RECORDING
from tests.service.uploads import test_upload_pages as upload_pages
from tests.service.uploads.test_upload_pages import ABSENT_ID, Clinic

clinic = upload_pages.clinic  # the upload pages' clinic: a logged-in client per role

TAG = re.compile(r"<[^>]+>")
FIGURE = re.compile(r'<script type="application/json" id="fig-simulation">(.*?)</script>')


@pytest.fixture
def analysed(clinic: Clinic) -> tuple[Clinic, dict]:
    body = clinic.upload(synthetic_csv(SHORT_RECORDING), json=True).json()
    clinic.wait_idle()
    run = clinic.client().get(f"/api/v1/analysis-runs/{body['analysis_run_id']}").json()
    assert run["status"] == "succeeded", run["error"]
    return clinic, run


def visible(page: str) -> str:
    """The page's text as read: tags dropped, entities decoded, spaces collapsed."""
    return " ".join(html.unescape(TAG.sub(" ", page)).split())


def page_of(clinic: Clinic, run: dict, role: str = "clinician", **query):
    return clinic.client(role).get(f"/recordings/{run['recording_id']}", params=query)


def calibrate(clinic: Clinic, run: dict) -> int:
    """A calibration on the coarse mesh, run by the job itself."""
    with session_factory(clinic.database_url)() as session:
        row = simulations.create_simulation(
            session=session, analysis_run_id=run["id"], parameters=CHEAP_CALIBRATION, user=None
        )
    context = app_dispatcher(clinic.client().app).context
    assert simulate_run(row.id, context) == "succeeded"
    return row.id


def test_clinicians_get_the_form_and_therapists_the_section_only(analysed):
    clinic, run = analysed
    page = page_of(clinic, run)
    assert page.status_code == 200
    assert "Check against the model</button>" in page.text
    assert "Calibrate M and μ</button>" in page.text
    assert 'name="skin_modulus_mpa"' in page.text and 'value="0.25"' in page.text
    assert "has not been checked against the model yet" in page.text
    therapist = page_of(clinic, run, "therapist")
    assert therapist.status_code == 200
    assert "Check against the model" in therapist.text
    assert 'name="skin_modulus_mpa"' not in therapist.text
    assert page_of(clinic, run, "admin").status_code == 403


def test_the_page_shows_the_standard_and_the_calibrated_values(analysed):
    clinic, run = analysed
    simulation_id = calibrate(clinic, run)
    api = clinic.client("therapist").get(f"/api/v1/simulation-runs/{simulation_id}").json()

    page = page_of(clinic, run, "therapist")

    assert page.status_code == 200
    text = visible(page.text)
    assert "Standard and calibrated values" in text
    assert f"{format_number(run['mu_kpa'])} kPa" in text
    assert f"{format_number(api['mu_calibrated_kpa'])} kPa" in text
    low, high = api["mu_calibrated_ci95_low_kpa"], api["mu_calibrated_ci95_high_kpa"]
    assert f"{format_number(low)}–{format_number(high)} kPa" in text
    assert f"{format_permeability(run['k_m2'])} m² (M = {format_number(0.3)})" in text
    calibrated_m = format_number(api["m_calibrated"])
    assert f"{format_permeability(api['k_calibrated_m2'])} m² (M = {calibrated_m})" in text
    assert f"{format_number(api['rmse_mm'])} mm" in text
    assert f"{format_number(api['rmse_pct'])} % of the total drop" in text
    for hold in api["result"]["check"]["holds"]:
        for key in (
            "measured_u_eu_mm",
            "simulated_u_eu_mm",
            "measured_u_ed_mm",
            "simulated_u_ed_mm",
        ):
            assert format_number(hold[key]) in text, key
    figure = json.loads(FIGURE.search(page.text).group(1))
    names = [trace["name"] for trace in figure["data"]]
    assert names == ["Measured (mm)", "Simulated at the gauge (mm)"]
    assert figure["layout"]["xaxis"]["title"]["text"] == "Time (min)"
    assert len(figure["layout"]["shapes"]) == len(run["result"]["cycles"])  # holds shaded


def test_a_request_from_the_page_makes_a_new_simulation(analysed):
    clinic, run = analysed
    answer = clinic.client().post(
        f"/recordings/{run['recording_id']}/simulations",
        data={"run": str(run["id"]), "kind": "check", "skin_modulus_mpa": "0,3", "mesh": "coarse"},
        follow_redirects=False,
    )
    assert answer.status_code == 303
    assert (
        answer.headers["location"]
        == f"/recordings/{run['recording_id']}?run={run['id']}#simulations"
    )
    app_dispatcher(clinic.client().app).wait_idle()
    listed = clinic.client().get(f"/api/v1/analysis-runs/{run['id']}/simulations").json()
    assert [(s["kind"], s["status"]) for s in listed] == [("check", "succeeded")]
    shown = clinic.client().get(f"/api/v1/simulation-runs/{listed[0]['id']}").json()
    assert shown["parameters"]["skin_modulus_mpa"] == 0.3


def test_a_bad_skin_stiffness_is_refused_with_the_value_kept(analysed):
    clinic, run = analysed
    answer = clinic.client().post(
        f"/recordings/{run['recording_id']}/simulations",
        data={"run": str(run["id"]), "kind": "calibration", "skin_modulus_mpa": "-2"},
    )
    assert answer.status_code == 422
    assert "The skin stiffness E_s is not valid" in html.unescape(answer.text)
    assert 'value="-2"' in answer.text
    assert clinic.client().get(f"/api/v1/analysis-runs/{run['id']}/simulations").json() == []


def test_a_post_without_the_csrf_token_is_refused(analysed):
    clinic, run = analysed
    client = clinic.client()
    token = client.headers.pop("X-CSRF-Token")
    try:
        answer = client.post(
            f"/recordings/{run['recording_id']}/simulations",
            data={"run": str(run["id"]), "kind": "check", "skin_modulus_mpa": "0.25"},
        )
    finally:
        client.headers["X-CSRF-Token"] = token
    assert answer.status_code == 403


def test_the_run_must_belong_to_the_recording(analysed):
    clinic, run = analysed
    answer = clinic.client().post(
        f"/recordings/{ABSENT_ID}/simulations",
        data={"run": str(run["id"]), "kind": "check", "skin_modulus_mpa": "0.25"},
    )
    assert answer.status_code == 404


def test_the_progress_poll_answers_the_state_and_is_not_audited(analysed):
    clinic, run = analysed
    with session_factory(clinic.database_url)() as session:
        row = simulations.create_simulation(
            session=session, analysis_run_id=run["id"], parameters=CHEAP_CALIBRATION, user=None
        )
    before = len(clinic.audit("therapist", "view", "simulation_run"))
    status = clinic.client("therapist").get(f"/simulations/{row.id}/status")
    assert status.json() == {
        "status": "queued",
        "progress": 0.0,
        "error": None,
        "finished": False,
        "step": None,
    }
    assert len(clinic.audit("therapist", "view", "simulation_run")) == before
    page = page_of(clinic, run)
    assert f'data-status-url="/simulations/{row.id}/status"' in page.text
    assert "/static/js/simulation-progress.js" in page.text
    assert clinic.client("admin").get(f"/simulations/{row.id}/status").status_code == 403
    assert clinic.client().get(f"/simulations/{ABSENT_ID}/status").status_code == 404


def test_a_failed_simulation_shows_its_reason(analysed):
    clinic, run = analysed
    limited = CHEAP_CALIBRATION.model_copy(update={"wall_time_s": 0.01})
    with session_factory(clinic.database_url)() as session:
        row = simulations.create_simulation(
            session=session, analysis_run_id=run["id"], parameters=limited, user=None
        )
    assert simulate_run(row.id, app_dispatcher(clinic.client().app).context) == "failed"
    text = visible(page_of(clinic, run).text)
    assert f"Simulation {row.id} failed." in text
    assert "the wall-time limit of 0.01 s was reached" in text
