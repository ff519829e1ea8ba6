"""The analysis page, the printable report and re-analysis, through the app."""

from __future__ import annotations

import html
import json
import re

import pytest

from app.analysis.models import AnalysisRun
from app.analysis.schemas import ReanalyseRequest
from app.analysis.service import reanalyse
from app.core.db import session_factory
from app.recordings.models import Recording
from app.web.numbers import format_number, format_permeability
from tests.service.uploads import test_upload_pages as upload_pages
from tests.service.uploads.test_upload_pages import ABSENT_ID, FAST, Clinic

# The upload pages' fixtures: a clinic with a client per role, and a short recording.
clinic = upload_pages.clinic
fast_csv = upload_pages.fast_csv

FIGURE = re.compile(r'<script type="application/json" id="fig-(?:recording|report)">(.*?)</script>')


@pytest.fixture
def analysed(clinic: Clinic, fast_csv: bytes) -> tuple[Clinic, dict]:
    """The clinic with one uploaded and analysed recording; the API's view of its run."""
    body = clinic.upload(fast_csv, json=True).json()
    clinic.wait_idle()
    run = clinic.client().get(f"/api/v1/analysis-runs/{body['analysis_run_id']}").json()
    assert run["status"] == "succeeded", run["error"]
    return clinic, run


def figure_of(page: str) -> dict:
    match = FIGURE.search(page)
    assert match, "the page carries no figure"
    return json.loads(match.group(1))


def test_the_analysis_page_shows_the_apis_numbers(analysed):
    clinic, run = analysed
    page = clinic.client().get(f"/recordings/{run['recording_id']}")
    assert page.status_code == 200
    text = html.unescape(page.text)
    headline = run["result"]["result"]
    assert f"{format_number(headline['mu_kpa'])} kPa" in text
    low, high = headline["mu_kpa_ci95"]
    assert f"{format_number(low)}–{format_number(high)} kPa" in text
    assert f"{format_permeability(headline['k_m2'])} m²" in text
    assert run["estimator_version"] in text
    for cycle in run["result"]["cycles"]:
        for key in ("delta_c_undrained_mm", "delta_c_drained_mm", "chi", "mu_kpa", "mu_kpa_eq20"):
            assert format_number(cycle[key]) in text, key
    assert f'href="/api/v1/recordings/{run["recording_id"]}/raw"' in page.text
    assert f"/recordings/{run['recording_id']}/report?run={run['id']}" in page.text


def test_the_chart_shades_every_hold_and_draws_the_split(analysed):
    clinic, run = analysed
    figure = figure_of(clinic.client("therapist").get(f"/recordings/{run['recording_id']}").text)
    cycles = run["result"]["cycles"]
    assert len(figure["layout"]["shapes"]) == len(cycles) == len(FAST.pressures_mmhg)
    names = [trace["name"] for trace in figure["data"]]
    assert "Fitted creep line" in names and "Undrained drop ΔC_u" in names
    assert "Chamber pressure (mmHg)" in names
    drop = next(t for t in figure["data"] if t["name"] == "Undrained drop ΔC_u")
    # Each drop is drawn from the baseline down to the creep line: ΔC_u as the run stored it.
    drawn = [drop["y"][i] - drop["y"][i + 1] for i in range(0, len(drop["y"]), 3)]
    stored = [cycle["delta_c_undrained_mm"] for cycle in cycles]
    assert drawn == pytest.approx(stored, abs=1e-3)
    assert figure["layout"]["xaxis"]["title"]["text"] == "Time (min)"


def test_the_analysis_page_is_for_clinical_roles_and_audited(analysed):
    clinic, run = analysed
    path = f"/recordings/{run['recording_id']}"
    assert clinic.client("admin").get(path).status_code == 403
    assert clinic.client("admin").get(f"{path}/report").status_code == 403
    assert clinic.client().get(f"/recordings/{ABSENT_ID}").status_code == 404
    assert clinic.client().get(f"{path}?run={ABSENT_ID}").status_code == 404
    assert clinic.client().get(f"/recordings/{ABSENT_ID}/report").status_code == 404
    before = len(clinic.audit("therapist", "view", "recording"))
    assert clinic.client("therapist").get(path).status_code == 200
    assert len(clinic.audit("therapist", "view", "recording")) == before + 1
    assert clinic.audit("therapist", "view", "analysis_run")


def test_reanalysis_makes_a_new_run_and_keeps_the_old(analysed):
    clinic, run = analysed
    recording_id = run["recording_id"]
    page = clinic.client().get(f"/recordings/{recording_id}").text
    assert f'action="/recordings/{recording_id}/reanalyse"' in page
    form = {
        "run": str(run["id"]),
        "circumference_mm": str(run["parameters"]["circumference_mm"]),
        "r0_mm": str(run["parameters"]["r0_mm"]),
        "b_mm": "30",
        "chamber_width_mm": "90",
        "test": "two-chamber",
        "m": "0.25",
    }
    answer = clinic.client().post(
        f"/recordings/{recording_id}/reanalyse", data=form, follow_redirects=False
    )
    assert answer.status_code == 303
    new_id = int(re.search(r"run=(\d+)", answer.headers["location"]).group(1))
    assert new_id != run["id"]
    clinic.wait_idle()
    new = clinic.client().get(f"/api/v1/analysis-runs/{new_id}").json()
    old = clinic.client().get(f"/api/v1/analysis-runs/{run['id']}").json()
    assert new["parameters"]["m"] == 0.25 and old["parameters"]["m"] == run["parameters"]["m"]
    assert old["k_m2"] == run["k_m2"] and new["k_m2"] != run["k_m2"]
    page = html.unescape(clinic.client().get(f"/recordings/{recording_id}").text)
    assert f"?run={run['id']}" in page and f"?run={new_id}" in page
    assert "M 0.3 → 0.25" in page
    earlier = clinic.client().get(f"/recordings/{recording_id}?run={run['id']}").text
    assert "This is an earlier run" in earlier


def test_reanalysis_is_refused_with_words_and_makes_no_run(analysed):
    clinic, run = analysed
    recording_id = run["recording_id"]
    runs = clinic.count(AnalysisRun)
    bad = {"re_mm": "50", "r0_mm": "60", "b_mm": "30", "chamber_width_mm": "90", "m": "0.3"}
    page = clinic.client().post(f"/recordings/{recording_id}/reanalyse", data=bad)
    assert page.status_code == 422
    assert "must be smaller than the outer radius" in page.text
    assert (
        clinic.client("therapist")
        .post(f"/recordings/{recording_id}/reanalyse", data={"m": "0.25"})
        .status_code
        == 403
    )
    client = clinic.client()
    token = client.headers.pop("X-CSRF-Token")
    try:
        refused = client.post(f"/recordings/{recording_id}/reanalyse", data={"m": "0.25"})
    finally:
        client.headers["X-CSRF-Token"] = token
    assert refused.status_code == 403
    assert clinic.count(AnalysisRun) == runs


def test_a_queued_run_renders_its_progress(analysed):
    clinic, run = analysed
    with session_factory(clinic.database_url)() as session:
        queued = reanalyse(
            session=session,
            recording_id=run["recording_id"],
            request=ReanalyseRequest(m=0.2),
            user=clinic.users["clinician"],
        )
    page = clinic.client().get(f"/recordings/{run['recording_id']}?run={queued.id}").text
    assert "data-run-progress" in page and "Waiting for the analysis to start" in page
    progress = clinic.client().get(f"/recordings/{run['recording_id']}/progress?run={queued.id}")
    assert progress.status_code == 200 and 'http-equiv="refresh"' in progress.text


def test_the_report_holds_what_the_patient_record_needs(analysed):
    clinic, run = analysed
    page = clinic.client().get(f"/recordings/{run['recording_id']}/report")
    assert page.status_code == 200
    text = html.unescape(page.text)
    assert clinic.patient.study_code in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page.text
    assert "<script>alert(1)" not in page.text
    with session_factory(clinic.database_url)() as session:
        sha256 = session.get(Recording, run["recording_id"]).sha256
    # The method in a clinician's words, not the equations' numbers.
    assert "How it was measured: the tissue stiffness (shear modulus μ)" in text
    assert "fluid mobility (permeability k)" in text
    assert "METHOD.md" not in text and "eq. 2" not in text
    assert run["estimator_version"] in text
    assert sha256 in text
    assert f"{format_number(run['mu_kpa'])} kPa" in text
    figure = figure_of(page.text)
    assert figure["layout"]["width"] <= 688  # A4 text width at 14 mm margins
