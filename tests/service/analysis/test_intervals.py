"""Both intervals of a headline number, and which part dominates the total, from real results."""

from __future__ import annotations

import json

from hypothesis import given
from hypothesis import strategies as st

from app.analysis.intervals import PART_WORDS, dominant_part, shown_intervals
from app.analysis.presentation import AnalysisHeadline, m_words
from app.analysis.result import StoredAnalysis, StoredPart
from estimator import analyze
from estimator.analysis import AnalysisParams
from estimator.synthetic import DemoParameters, synthesize

PARAMS = DemoParameters(sampling_hz=10.0)


def stored(m: float = 0.3) -> StoredAnalysis:
    result = analyze(synthesize(PARAMS), PARAMS.geometry, AnalysisParams(m=m))
    return StoredAnalysis.model_validate(json.loads(json.dumps(result.to_json())))


def test_the_headline_names_both_intervals_and_the_largest_part():
    found = stored()
    headline = AnalysisHeadline.of(found)
    k = headline.k_intervals
    assert k is not None and k.noise == found.result.k_m2_ci95_noise
    assert k.total == found.result.k_m2_ci95
    assert [p.words for p in k.parts] == [PART_WORDS[p.part] for p in found.result.k_m2_ci95_parts]
    widest = dominant_part(found.result.k_m2_ci95_parts)
    assert k.dominant_words == f"The total interval is set mostly by {PART_WORDS[widest.part]}."
    assert sum(p.dominant for p in k.parts) == 1
    assert headline.mu_intervals.noise == found.result.mu_kpa_ci95_noise


def test_the_m_of_the_standard_k_is_named():
    assert AnalysisHeadline.of(stored()).m_words == "with the paper's M = 0.300"
    assert AnalysisHeadline.of(stored(0.25)).m_words == m_words(0.25)
    assert "given for this run" in m_words(0.25)


@given(
    st.lists(
        st.tuples(st.sampled_from(sorted(PART_WORDS)), st.floats(0.1, 10), st.floats(1, 100)),
        min_size=1,
        max_size=4,
    )
)
def test_the_dominant_part_is_the_widest_on_a_log_scale(raw):
    parts = [StoredPart(part=n, low=low, high=low * f) for n, low, f in raw]
    top = dominant_part(parts)
    # Ratios equal but for the last bit (low × f / low) may go either way.
    assert all(p.high / p.low <= top.high / top.low * (1 + 1e-12) for p in parts)
    assert shown_intervals(None, None, parts).dominant_words.endswith(f"{PART_WORDS[top.part]}.")
