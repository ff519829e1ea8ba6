"""A clinician plans two regimens for a demo patient in a real browser: the page runs them on
the queue, reloads itself while they run, and its table shows the API's numbers."""

from __future__ import annotations

import re

from app.web.numbers import format_number
from tests.browser.conftest import log_in, screenshot

PLAN_TIMEOUT_MS = 240_000
REGIMENS = {
    1: {"name": "sequential 60", "mode": "sequential", "pressures_mmhg": "60, 50", "hold_s": "10"},
    2: {"name": "uniform 50", "mode": "uniform", "pressures_mmhg": "50, 50", "hold_s": "20"},
}
TIMES = {"widths_mm": "60", "inflation_s": "4", "deflation_s": "4", "pause_s": "10"}


def fill_regimen(page, n: int, values: dict[str, str]) -> None:
    for name, value in {**TIMES, **values, "session_min": "2"}.items():
        field = page.locator(f"#f-r{n}_{name}")
        if name == "mode":
            field.select_option(value)
        else:
            field.fill(value)


def latest_left_k(trend: dict) -> float | None:
    """k of the left leg at the latest visit that measured it (what a plan rests on)."""
    points = [p for v in trend["visits"] for p in v["limbs"] if p["limb"] == "left"]
    return points[-1]["k_m2"] if points else None


def demo_patient_with_an_analysed_left_leg(page) -> int:
    """The first demo patient whose left leg has a reported k (the seed's analyses run in
    the background after the start)."""
    for _ in range(120):
        for patient in page.request.get("/api/v1/patients").json()["items"]:
            trend = page.request.get(f"/api/v1/patients/{patient['id']}/trend").json()
            if latest_left_k(trend) is not None:
                return int(patient["id"])
        page.wait_for_timeout(1000)
    raise AssertionError("no demo patient has an analysed left leg")


def test_a_clinician_plans_two_regimens_and_the_table_shows_the_apis_numbers(page, live_server):
    log_in(page, "clinician")
    patient_id = demo_patient_with_an_analysed_left_leg(page)
    page.goto(f"/patients/{patient_id}/plan")
    assert "not a prescription" in page.locator("#plan-caveat").inner_text()
    page.locator("#f-leg").select_option("left")
    page.locator("#f-tissue").select_option("standard")
    page.locator("#f-model").select_option("linear")
    page.locator("#f-mesh").select_option("coarse")
    for n, values in REGIMENS.items():
        fill_regimen(page, n, values)
    page.get_by_role("button", name="Run the plan").click()
    page.wait_for_url(re.compile(r"/plan\?plan=\d+$"))
    plan_id = int(page.url.rsplit("=", 1)[1])
    page.wait_for_selector("#plan-table", timeout=PLAN_TIMEOUT_MS)
    page.wait_for_selector("#plan-chart .main-svg")
    screenshot(page, "plan-two-regimens")

    plan = page.request.get(f"/api/v1/plans/{plan_id}").json()
    assert plan["status"] == "succeeded"
    assert [r["name"] for r in plan["results"]] == [v["name"] for v in REGIMENS.values()]
    for result in plan["results"]:
        row = page.locator(f'#plan-table tr[data-regimen="{result["name"]}"]')
        for field, value in (
            ("volume_ml_per_session", result["volume_ml_per_session"]),
            ("volume_ml_per_cycle", result["volume_ml_per_cycle"][-1]),
            ("peak_pore_pressure_kpa", result["peak_pore_pressure_kpa"]),
        ):
            assert row.locator(f'[data-field="{field}"]').inner_text() == format_number(value)
    assert "standard values of analysis run" in page.locator("#plan-tissue").inner_text()
