"""A therapist records the treatment of a visit and finds it on the trend charts."""

from __future__ import annotations

import uuid

from tests.browser.conftest import log_in, screenshot
from tests.browser.pages import open_patient, traces, wait_for_analyses

TABLET = {"width": 768, "height": 1024}


def fill_visit(page, *, when: str, mode: str, pressures: str) -> None:
    page.get_by_label("Date and time of day").fill(when)
    page.get_by_label("UTC offset").fill("+01:00")
    page.get_by_label("Mode").fill(mode)
    page.get_by_label("Chambers").fill("6")
    page.get_by_label("Pressure per chamber").fill(pressures)
    page.get_by_label("Inflation").fill("15")
    page.get_by_label("Hold").fill("25")
    page.get_by_label("Deflation").fill("12")
    page.get_by_label("Session length").fill("40")
    page.get_by_label("Sessions per day").fill("2")
    page.get_by_label("Bandaging").fill("multilayer short-stretch")
    page.get_by_label("Stockings").fill("flat-knit class 3")


def test_therapist_records_ipc_settings_and_sees_them_on_the_trend(page) -> None:
    log_in(page, "therapist")
    patient_id = open_patient(page, "DEMO-002")
    wait_for_analyses(page, patient_id)
    previous_visit = page.locator(".timeline h3 a").first.inner_text()[:10]  # newest first
    page.get_by_role("link", name="New visit").click()
    page.wait_for_url(f"**/patients/{patient_id}/visits/new")
    mode = f"gradient-{uuid.uuid4().hex[:6]}"
    # One pressure short of six chambers: refused, with the message on the pressure field.
    fill_visit(page, when="2026-04-20T10:15", mode=mode, pressures="70, 60, 50, 45, 40")
    screenshot(page, "visit-form-1280")
    page.get_by_role("button", name="Create visit").click()
    page.get_by_role("alert").wait_for()
    assert "5 values for 6 chambers" in page.locator("#e-ipc_pressures_mmhg").inner_text()
    assert page.get_by_label("Mode").input_value() == mode  # what was typed is kept
    page.set_viewport_size(TABLET)
    screenshot(page, "visit-form-768")
    page.set_viewport_size({"width": 1280, "height": 900})

    page.get_by_label("Pressure per chamber").fill("70, 60, 50, 45, 40, 30")
    page.get_by_role("button", name="Create visit").click()
    page.wait_for_url("**/visits/*")
    assert "70, 60, 50, 45, 40, 30 mmHg" in page.locator(".treatment-facts").inner_text()
    assert page.get_by_role("link", name="Upload recording").count() == 0  # clinicians only

    page.goto(f"/patients/{patient_id}")
    page.wait_for_function("() => document.querySelector('[data-figure=\"fig-trend-mu\"]').data")
    expected = (
        f"IPC: {mode}; 6 chambers; 70/60/50/45/40/30 mmHg; "
        "inflation 15 s, hold 25 s, deflation 12 s; 40 min sessions, 2 per day"
    )
    for figure in ("fig-trend-mu", "fig-trend-k"):
        bands = next(t for t in traces(page, figure) if t["role"] == "treatment")
        last = bands["hovertext"][-1]
        assert expected in last
        assert "Bandaging: multilayer short-stretch" in last
        assert "Stockings: flat-knit class 3" in last
        assert f"{previous_visit} → 2026-04-20" in last  # in effect since the previous visit
    # Hovering the new band shows the settings in plotly's hover label.
    band = page.locator('[data-figure="fig-trend-mu"] .bars .point').last
    band.scroll_into_view_if_needed()
    box = band.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + 8)
    hover = page.locator('[data-figure="fig-trend-mu"] .hoverlayer')
    hover.get_by_text("70/60/50/45/40/30 mmHg", exact=False).wait_for()
    screenshot(page, "patient-treatment-hover")


def test_therapist_is_refused_on_the_upload_page(page) -> None:
    log_in(page, "therapist")
    patient_id = open_patient(page, "DEMO-001")
    page.goto(f"/patients/{patient_id}")
    visit_link = page.locator(".timeline h3 a").first
    visit_id = visit_link.get_attribute("href").split("/")[-1]
    response = page.goto(f"/visits/{visit_id}/upload")
    assert response.status == 403
    heading = page.get_by_role("heading", level=1).inner_text()
    assert "You do not have access to this page" in heading
    assert "clinician" in page.locator(".lead").inner_text()
