"""The analysis page in a clinician's words: the findings with their details, both intervals
of each number with what dominates, the M of k, both drops per hold and plain labels."""

from __future__ import annotations

import html
import re

import pytest

from app.analysis.findings import WORDS, all_findings
from app.analysis.intervals import PART_WORDS, dominant_part
from app.analysis.result import StoredAnalysis
from app.web.numbers import format_number, format_permeability
from estimator.flags import minutes_seconds
from tests.estimator import clinic as cases
from tests.service.uploads import test_upload_pages as upload_pages
from tests.service.uploads.test_upload_pages import Clinic

clinic = upload_pages.clinic

TAG = re.compile(r"<[^>]+>")


def visible(page: str) -> str:
    return " ".join(html.unescape(TAG.sub(" ", page)).split())


def analysed_page(clinic: Clinic, case: cases.Case, tmp_path) -> tuple[str, StoredAnalysis]:
    path = tmp_path / "recording.csv"
    cases.write(case, path)
    body = clinic.upload(path.read_bytes(), json=True).json()
    clinic.wait_idle()
    run = clinic.client().get(f"/api/v1/analysis-runs/{body['analysis_run_id']}").json()
    assert run["status"] == "succeeded", run["error"]
    page = clinic.client().get(f"/recordings/{run['recording_id']}")
    assert page.status_code == 200
    return visible(page.text), StoredAnalysis.model_validate(run["result"])


def test_steps_and_drift_are_worded_with_their_time_size_and_rate(clinic, tmp_path):
    case = cases.Case(gauge=cases.Gauge(steps=((150.0, 0.5),), drift_mm_per_min=0.3))
    text, stored = analysed_page(clinic, case, tmp_path)
    assert "What the analysis found" in text
    assert "Sudden step in the circumference" in text and "Gauge drift" in text
    step = next(f for f in all_findings(stored) if f.code == "step")
    assert f"at {minutes_seconds(step.time_s)} into the recording" in text
    assert f"size {step.size_mm:+.2f} mm" in text
    drift = next(f for f in all_findings(stored) if f.code == "drift")
    assert f"rate {drift.rate_mm_per_min:+.3f} mm/min" in text
    assert f"uncertainty ± {format_number(drift.value)} mm/min" in text


def test_an_incomplete_hold_says_why(clinic, tmp_path):
    text, stored = analysed_page(clinic, cases.Case(gauge=cases.Gauge(start_s=90.0)), tmp_path)
    (hold,) = [h for h in stored.excluded_holds if h.code == "starts_loaded"]
    seen = WORDS["starts_loaded"].seen
    assert (
        f"{seen[0].upper()}{seen[1:]} (hold {hold.index + 1}, {hold.pressure_mmhg:.0f} mmHg)"
        in text
    )
    assert WORDS["starts_loaded"].meaning in text


def test_both_intervals_with_their_parts_and_the_m_of_k(clinic, tmp_path):
    text, stored = analysed_page(clinic, cases.Case(), tmp_path)
    found = stored.result
    assert "Tissue stiffness (shear modulus μ)" in text
    assert "Fluid mobility (permeability k)" in text
    low, high = found.mu_kpa_ci95_noise
    assert f"measurement noise only: {format_number(low)}–{format_number(high)} kPa" in text
    low, high = found.mu_kpa_ci95
    assert f"total: {format_number(low)}–{format_number(high)} kPa" in text
    low, high = found.k_m2_ci95_noise
    assert (
        f"measurement noise only: {format_permeability(low)}–{format_permeability(high)} m²" in text
    )
    for part in found.k_m2_ci95_parts:
        assert f"{PART_WORDS[part.part]}: {format_permeability(part.low)}–" in text
    top = dominant_part(found.k_m2_ci95_parts)
    assert f"The total interval is set mostly by {PART_WORDS[top.part]}." in text
    assert "with the paper's M = 0.300" in text


def test_the_cycle_table_gives_both_drops_in_plain_words(clinic, tmp_path):
    text, stored = analysed_page(clinic, cases.Case(), tmp_path)
    assert "Fast (undrained) drop from the start of the test (mm)" in text
    assert "Fast drop from this hold's own baseline (mm)" in text
    assert "Slow (drained) creep during the hold (mm)" in text
    for cycle in stored.cycles:
        assert format_number(cycle.delta_c_undrained_mm) in text
        assert format_number(cycle.delta_c_undrained_own_mm) in text
    # the symbols stay, in the details sections only
    page_symbols = text.split("Symbols and equations")
    assert len(page_symbols) >= 3 and "ΔC u" in page_symbols[-1] + page_symbols[-2]


@pytest.mark.parametrize("m", ["0.25"])
def test_k_not_determinable_gives_its_reason_and_upper_bound(clinic, tmp_path, m):
    path = tmp_path / "no-creep.csv"
    cases.write(cases.Case(limb=cases.Limb(k_m2=0.0)), path)
    body = clinic.upload(path.read_bytes(), json=True, m=m).json()
    clinic.wait_idle()
    run = clinic.client().get(f"/api/v1/analysis-runs/{body['analysis_run_id']}").json()
    text = visible(clinic.client().get(f"/recordings/{run['recording_id']}").text)
    found = run["result"]["result"]
    assert "not determinable" in text and found["k_reason"] in text
    assert f"k is at most {format_permeability(found['k_m2_upper95'])} m²" in text
    assert "with the M given for this run, M = 0.250" in text
    meaning = WORDS["no_creep"].meaning
    assert f"{meaning[:1].upper()}{meaning[1:]}. The estimator's reason {found['k_reason']}" in text
