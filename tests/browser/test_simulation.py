"""A clinician checks an analysis against the model and calibrates M and μ in a real browser:
the progress bar, the measured-vs-simulated chart, both value sets, and the trend switch."""

from __future__ import annotations

import math
import re

from app.demo.seed import synthetic_csv
from tests.browser.conftest import ARTIFACTS, log_in, screenshot
from tests.browser.test_upload_and_analysis import at_width, new_visit, wider_than_the_page
from tests.service.simulations.conftest import SHORT_RECORDING

SIMULATION_TIMEOUT_MS = 180_000


def upload_short_recording(page, tmp_path) -> int:
    """A one-hold recording uploaded through the pages; the id of its analysis run."""
    csv_path = tmp_path / "short.csv"
    csv_path.write_bytes(synthetic_csv(SHORT_RECORDING))
    new_visit(page)
    page.get_by_label("Drop the exported file here, or choose it").set_input_files(str(csv_path))
    page.wait_for_selector("#preview-chart .main-svg")
    page.get_by_label("Circumference C₀").fill(
        f"{2 * math.pi * SHORT_RECORDING.outer_radius_mm:.1f}"
    )
    page.get_by_label("Core radius R₀").fill(str(SHORT_RECORDING.core_radius_mm))
    page.get_by_label("Leg", exact=True).select_option("left")
    page.get_by_label("Affected by lymphoedema").select_option("true")
    page.wait_for_timeout(600)
    page.get_by_role("button", name="Upload and analyse").click()
    page.wait_for_url(re.compile(r"/recordings/\d+\?run=\d+$"), timeout=60_000)
    return int(re.findall(r"\d+", page.url.rsplit("/", 1)[1])[1])


def request(page, kind: str) -> None:
    section = page.locator("#simulations")
    section.get_by_label("Mesh").select_option("coarse")
    section.get_by_role("button", name=kind).click()
    page.wait_for_url(re.compile(r"#simulations$"))


def test_a_clinician_checks_and_calibrates_an_analysis(page, live_server, tmp_path):
    log_in(page, "clinician")
    run_id = upload_short_recording(page, tmp_path)
    section = page.locator("#simulations")
    assert section.get_by_label("Skin stiffness Es").input_value() == "0.25"
    assert "has not been checked against the model yet" in section.inner_text()

    request(page, "Check against the model")
    progress = section.locator("[data-simulation-progress]")
    if progress.count():  # a quick check may be over before the page is back
        screenshot(page, "simulation-progress")
    page.wait_for_selector("#simulation-chart .main-svg", timeout=SIMULATION_TIMEOUT_MS)
    assert "RMSE over the holds" in section.inner_text()
    checked = section.inner_text()
    assert re.search(r"Model check: (good fit|fair|poor: the model does not explain)", checked)
    assert "Simulator model version " in checked
    assert "Fast (undrained) drop, measured (mm)" in checked and "ueu" not in checked
    rows = section.locator("table.simulation-holds tbody tr")
    assert rows.count() == 1
    assert page.locator("#simulation-chart .shapelayer path").count() == 1  # the hold shaded
    screenshot(page, "simulation-check-1280")
    section.screenshot(path=str(ARTIFACTS / "simulation-section-check-1280.png"))

    request(page, "Calibrate M and μ")
    page.wait_for_selector("table.calibrated-values", timeout=SIMULATION_TIMEOUT_MS)
    values = section.locator("table.calibrated-values").inner_text()
    run = page.request.get(f"/api/v1/analysis-runs/{run_id}").json()
    (calibration,) = [
        s
        for s in page.request.get(f"/api/v1/analysis-runs/{run_id}/simulations").json()
        if s["kind"] == "calibration"
    ]
    assert calibration["status"] == "succeeded", calibration["error"]
    assert "(M = 0.300)" in values and "(this patient)" in values
    assert "with the paper's M = 0.300" in values and "this model's calibration" in values
    assert "What the calibrated intervals rest on: the interval of μ is dominated by" in (
        section.inner_text()
    )
    assert re.search(r"\(M = 0\.\d{3}\)", values.split("(M = 0.300)")[1])
    screenshot(page, "simulation-calibration-1280")
    at_width(page, 768)
    assert wider_than_the_page(page) == []
    screenshot(page, "simulation-calibration-768")
    section.screenshot(path=str(ARTIFACTS / "simulation-section-768.png"))
    at_width(page, 1280)

    # The calibration becomes the patient's value only when the clinician says so, with a reason.
    reported = page.locator("#reported")
    assert "standard values of run" in reported.locator("[data-reported-source]").inner_text()
    choose = reported.locator("form.reported-form").filter(
        has=page.get_by_role(
            "button", name=f"Report the calibrated values of calibration {calibration['id']}"
        )
    )
    choose.get_by_label("Reason").fill("skin stiffness measured; model-corrected values wanted")
    choose.get_by_role("button").click()
    page.wait_for_selector("[data-reported-source='calibrated']")
    said = reported.locator("[data-reported-source]").inner_text()
    assert f"calibrated values of calibration {calibration['id']}" in said
    assert "skin stiffness measured; model-corrected values wanted" in said
    recording_id = run["recording_id"]
    api = page.request.get(f"/api/v1/recordings/{recording_id}").json()["reported"]
    assert api["source"] == "calibrated" and api["simulation_run_id"] == calibration["id"]
    assert api["mu_kpa"] == calibration["mu_calibrated_kpa"]
    screenshot(page, "reported-calibrated-1280")

    patient_link = page.locator(".breadcrumbs a[href^='/patients/']").last
    patient_link.click()
    page.wait_for_selector("[data-figure='fig-trend-mu'] .main-svg")
    patient_path = page.url.split("#")[0].removeprefix(live_server.base_url)
    trend = page.request.get(f"/api/v1{patient_path}/trend").json()
    points = [p for v in trend["visits"] for p in v["limbs"] if p["recording_id"] == recording_id]
    assert [(p["source"], p["mu_kpa"]) for p in points] == [
        ("calibrated", calibration["mu_calibrated_kpa"])
    ]
    chart = page.locator("[data-figure='fig-trend-mu']")
    assert "absent from that view" in page.locator("#h-trends + *").locator("..").inner_text()
    chart.locator(".updatemenu-button", has_text="Calibrated values").click()
    page.wait_for_timeout(300)
    title = chart.locator(".gtitle").text_content()
    assert "(shear modulus μ), calibrated" in title
    shown = page.evaluate(
        """() => document.querySelector("[data-figure='fig-trend-mu']").data
            .filter((t) => t.visible !== false && (t.meta || {}).role === "calibrated measurement")
            .map((t) => t.y)"""
    )
    assert shown and all(len(y) >= 1 for y in shown)
    assert any(abs(v - calibration["mu_calibrated_kpa"]) < 1e-9 for y in shown for v in y)
    assert run["mu_kpa"] != calibration["mu_calibrated_kpa"]
    screenshot(page, "simulation-trend-calibrated")
