"""The analysis page says which values are reported for the recording, marks the reported
run in the run history, and lets a clinician (only) report another run, with a reason,
and change it back."""

from __future__ import annotations

import html
import re

from tests.service.pages import test_analysis_pages as analysis_pages
from tests.service.uploads import test_upload_pages as upload_pages
from tests.service.uploads.test_upload_pages import Clinic

# The analysis pages' fixtures: a clinic with a client per role and one analysed recording.
clinic = upload_pages.clinic
fast_csv = upload_pages.fast_csv
analysed = analysis_pages.analysed

REPORTED_SECTION = re.compile(r'<section class="card" id="reported".*?</section>', re.S)


def section(site: Clinic, recording_id: int, run_id: int, role: str = "clinician") -> str:
    page = site.client(role).get(f"/recordings/{recording_id}?run={run_id}")
    assert page.status_code == 200
    match = REPORTED_SECTION.search(page.text)
    assert match, "the page has no reported-values section"
    return match.group(0)


def words(markup: str) -> str:
    """The text of some markup, without its tags, spaces run together."""
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", markup)).split())


def test_a_clinician_reports_a_reanalysis_with_a_reason_and_changes_it_back(analysed):
    site, run = analysed
    recording_id = run["recording_id"]
    answer = site.client().post(f"/api/v1/recordings/{recording_id}/reanalyse", json={"m": 0.2})
    assert answer.status_code == 202, answer.text
    what_if = answer.json()["id"]
    site.wait_idle()

    shown = section(site, recording_id, what_if)
    assert f"standard values of run {run['id']}" in words(shown) and "upload's analysis" in words(
        shown
    )
    assert f"Report the standard values of run {what_if}" in words(shown)

    refused = site.client().post(
        f"/recordings/{recording_id}/reported",
        data={"run": str(what_if), "analysis_run_id": str(what_if), "reason": " "},
    )
    assert refused.status_code == 422 and "reason" in html.unescape(refused.text)
    chosen = site.client().post(
        f"/recordings/{recording_id}/reported",
        data={"run": str(what_if), "analysis_run_id": str(what_if), "reason": "M measured"},
        follow_redirects=False,
    )
    assert chosen.status_code == 303
    shown = section(site, recording_id, what_if)
    assert f"reports the standard values of run {what_if}" in words(shown)
    assert "“M measured”" in words(shown)
    assert f"Change back to the standard values of run {run['id']}" in words(shown)
    page = html.unescape(site.client().get(f"/recordings/{recording_id}?run={what_if}").text)
    history = page[page.index("Runs of this recording") :]
    assert re.search(rf"Run {what_if}</a>.*?reported", history, re.S)

    back = site.client().post(
        f"/recordings/{recording_id}/reported",
        data={"run": str(what_if), "analysis_run_id": str(run["id"]), "reason": "undo"},
        follow_redirects=False,
    )
    assert back.status_code == 303
    shown = section(site, recording_id, run["id"])
    assert f"reports the standard values of run {run['id']}" in words(shown)
    assert "“undo”" in words(shown)
    assert "History of the reported values (3)" in words(shown)

    therapist = section(site, recording_id, what_if, role="therapist")
    assert "<form" not in therapist
    refused = site.client("therapist").post(
        f"/recordings/{recording_id}/reported",
        data={"run": str(what_if), "analysis_run_id": str(what_if), "reason": "mine"},
    )
    assert refused.status_code == 403
