"""The estimator's findings in words: every code worded, none dropped, their numbers shown."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.analysis.findings import (
    WORDS,
    all_findings,
    finding_details,
    shown_finding,
    shown_findings,
)
from app.analysis.presentation import AnalysisHeadline, cycle_rows
from app.analysis.result import StoredAnalysis, StoredFinding
from estimator import analyze
from estimator.flags import FLAG_CODES, minutes_seconds
from estimator.geometry import Geometry
from tests import estimator as clinic_data
from tests.estimator import clinic

CASES = {
    "step-and-drift": clinic.Case(gauge=clinic.Gauge(steps=((150.0, 0.5),), drift_mm_per_min=0.3)),
    "starts-late": clinic.Case(gauge=clinic.Gauge(start_s=90.0)),
    "truncated": clinic.Case(gauge=clinic.Gauge(end_s=600.0, with_pressure=False)),
    "no-creep": clinic.Case(limb=clinic.Limb(k_m2=0.0)),
}


def stored_result(case: clinic.Case) -> tuple[dict, StoredAnalysis]:
    result = analyze(clinic.recording(case), Geometry.from_inputs(**clinic.geometry_inputs(case)))
    data = json.loads(json.dumps(result.to_json(), allow_nan=False))
    return data, StoredAnalysis.model_validate(data)


def test_every_code_of_the_estimator_has_its_words():
    assert set(WORDS) == set(FLAG_CODES)
    assert all(w.seen and w.meaning for w in WORDS.values())


@pytest.mark.parametrize("name", sorted(CASES))
def test_no_finding_of_a_real_result_is_dropped(name):
    data, stored = stored_result(CASES[name])
    codes = [f["code"] for f in data["findings"] + data["result"]["findings"]]
    codes += [f["code"] for c in data["cycles"] for f in c["findings"]]
    codes += [h["code"] for h in data["excluded_holds"]]
    codes += [data["result"]["k_reason_code"]] if data["result"]["k_reason_code"] else []
    shown = shown_findings(stored)
    assert codes, "the case raises findings"
    assert sorted({f.code for f in shown}) == sorted(set(codes))
    assert all(f.known and f.seen == WORDS[f.code].seen for f in shown)


def test_incomplete_holds_say_why_and_where():
    _, started = stored_result(CASES["starts-late"])
    _, ended = stored_result(CASES["truncated"])
    (loaded,) = [f for f in shown_findings(started) if f.code == "starts_loaded"]
    assert loaded.seen == "incomplete hold: no baseline before it"
    assert loaded.where.startswith("hold 1, ") and loaded.severity_words == "gives no number"
    (cut,) = [f for f in shown_findings(ended) if f.code == "truncated"]
    assert cut.seen == "incomplete hold: never released"
    hold = ended.excluded_holds[0]
    assert cut.where == f"hold {hold.index + 1}, {hold.pressure_mmhg:.0f} mmHg"
    assert f"the recording ends at {minutes_seconds(hold.t_release_s)} into the recording" in (
        cut.details
    )
    assert any(d.startswith("released at ") for d in loaded.details)


def test_a_step_and_the_drift_carry_their_time_size_and_rate():
    _, stored = stored_result(CASES["step-and-drift"])
    steps = [f for f in all_findings(stored) if f.code == "step"]
    assert steps
    for step in steps:
        details = finding_details(step)
        assert f"at {minutes_seconds(step.time_s)} into the recording" in details
        assert f"size {step.size_mm:+.2f} mm" in details
    (drift,) = [f for f in shown_findings(stored) if f.code == "drift"]
    assert any(d.startswith("rate ") and "mm/min" in d for d in drift.details)
    assert any(d.startswith("uncertainty ± ") for d in drift.details)


def test_no_creep_is_worded_with_its_consequence():
    _, stored = stored_result(CASES["no-creep"])
    (none,) = [f for f in shown_findings(stored) if f.code == "no_creep"]
    assert "not determinable" in none.meaning
    assert none.message == stored.result.k_reason and none.severity == "excluded"
    assert stored.result.k_m2 is None and stored.result.k_m2_upper95 is not None


@given(code=st.from_regex(r"[a-z_]{3,20}", fullmatch=True), message=st.text(min_size=1))
def test_an_unknown_code_is_shown_with_its_sentence(code, message):
    if code in WORDS:
        return
    shown = shown_finding(StoredFinding(code=code, message=message), "the whole test")
    assert not shown.known
    assert shown.meaning == message and shown.seen == code.replace("_", " ")


def test_a_result_before_codes_keeps_its_sentences():
    _, stored = stored_result(CASES["truncated"])
    old = StoredAnalysis.model_validate(
        {
            "result": stored.result.model_dump(exclude={"findings"}),
            "warnings": ["an old warning"],
        }
    )
    assert [f.meaning for f in shown_findings(old)] == ["an old warning"]


@pytest.mark.parametrize("name", ["result-0.1.0.json", "result-0.1.0-no-creep.json"])
def test_a_stored_result_of_the_earlier_estimator_is_shown_as_it_was(name):
    data = json.loads((Path(clinic_data.__file__).with_name("data") / name).read_text())
    stored = StoredAnalysis.model_validate(data)
    sentences = data.get("warnings", []) + [f for c in data["cycles"] for f in c["flags"]]
    assert [f.message for f in shown_findings(stored)] == sentences
    headline = AnalysisHeadline.of(stored)
    assert headline.mu_kpa == data["result"]["mu_kpa"]
    assert headline.m_words.startswith("with ")
    assert all(row.finding_words == row.flags for row in cycle_rows(stored))
