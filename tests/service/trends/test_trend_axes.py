"""The trend charts' axes and views: log ticks printed in full, dates without times (never
two ticks on one day), a note where a view has nothing to show, and which values each
point reports."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta

from hypothesis import given
from hypothesis import strategies as st

from app.trends.charts import CALIBRATED, MU, K, date_axis, log_ticks, trend_figure
from app.trends.schemas import LimbPoint, TrendRead, TrendVisit
from app.visits.schemas import Treatment

DAY_MS = 86_400_000


@given(
    low_exponent=st.floats(min_value=-16, max_value=-9),
    span_decades=st.floats(min_value=0.01, max_value=4),
)
def test_log_ticks_are_few_in_range_and_printed_in_full(low_exponent, span_decades):
    low = 10.0**low_exponent
    high = low * 10.0**span_decades
    ticks, labels = log_ticks([low, high])
    assert 1 <= len(ticks) <= 8 and len(labels) == len(ticks)
    assert ticks == sorted(ticks)
    assert all(low / 1.5 <= t <= high * 1.5 for t in ticks)
    assert all("× 10" in label for label in labels)  # never a bare minor digit 2…9
    if span_decades >= math.log10(4):  # wide enough for 1, 2 and 5 (or decades)
        assert len(ticks) >= 2


def visit(day: int, points: list[LimbPoint]) -> TrendVisit:
    return TrendVisit(
        visit_id=day + 1,
        visit_at=datetime(2026, 3, 2, 8, 15, tzinfo=UTC) + timedelta(days=day),
        visit_utc_offset_min=60,
        days_since_baseline=float(day),
        treatment=Treatment(),
        limbs=points,
        affected_to_unaffected=None,
    )


def point(mu_kpa: float, k_m2: float | None, source: str = "standard") -> LimbPoint:
    return LimbPoint(
        limb="left",
        affected=True,
        recording_id=1,
        analysis_run_id=1,
        source=source,
        mu_kpa=mu_kpa,
        mu_ci95_kpa=(mu_kpa - 1, mu_kpa + 1),
        k_m2=k_m2,
        k_ci95_m2=(k_m2 / 2, k_m2 * 2) if k_m2 else None,
        k_status="determined" if k_m2 else "not_determinable",
        mu_change_kpa=None,
        mu_change_pct=None,
        k_change_m2=None,
        k_change_pct=None,
    )


def test_visits_a_day_apart_get_one_tick_a_day_and_no_times():
    axis = date_axis([visit(0, []), visit(1, [])])
    assert axis["dtick"] >= DAY_MS and axis["dtick"] % DAY_MS == 0
    assert "%H" not in axis["tickformat"] and "%M" not in axis["tickformat"]


def test_an_empty_calibrated_view_says_why_and_each_point_says_what_it_reports():
    trend = TrendRead(
        patient_id=1,
        study_code="P-1",
        baseline_visit_id=1,
        visits=[visit(0, [point(8.0, 1e-13)]), visit(1, [point(9.0, 2e-13, "calibrated")])],
    )
    for quantity in (MU, K):
        figure = trend_figure(trend, quantity)
        (menu,) = figure["layout"]["updatemenus"]
        standard, calibrated = (button["args"][1]["annotations"] for button in menu["buttons"])
        assert standard == [] and figure["layout"]["annotations"] == []
        (note,) = calibrated
        assert "No calibrated values" in note["text"]
        (measured,) = [t for t in figure["data"] if t["meta"]["role"] == "measurement"]
        assert measured["meta"]["sources"] == ["standard", "calibrated"]
        assert measured["marker"]["symbol"] == ["circle", "diamond"]
        assert "reported: calibrated values" in measured["hovertext"][1]
        axis = figure["layout"]["xaxis"]
        assert axis["title"]["text"] == "Visit date" and figure["layout"]["yaxis2"]["title"]
    k_axis = trend_figure(trend, K)["layout"]["yaxis2"]
    assert k_axis["type"] == "log" and k_axis["tickmode"] == "array"
    assert all("× 10" in label for label in k_axis["ticktext"])
    assert CALIBRATED["k"].view == "calibrated"
