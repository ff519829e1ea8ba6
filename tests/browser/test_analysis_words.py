"""The analysis page read in a real browser: the findings, intervals and labels in words, the
symbols and equation numbers behind a details section."""

from __future__ import annotations

import re

from tests.browser.conftest import log_in, screenshot
from tests.browser.test_upload_and_analysis import new_visit
from tests.estimator import clinic as cases

STEP_AND_DRIFT = cases.Case(gauge=cases.Gauge(steps=((150.0, 0.5),), drift_mm_per_min=0.3))


def upload_case(page, tmp_path, case: cases.Case) -> None:
    path = tmp_path / "case.csv"
    cases.write(case, path)
    new_visit(page)
    page.get_by_label("Drop the exported file here, or choose it").set_input_files(str(path))
    page.wait_for_selector("#preview-chart .main-svg")
    page.get_by_label("Circumference C₀").fill(f"{case.circumference_mm:.1f}")
    page.get_by_label("Core radius R₀").fill(str(case.limb.r0_mm))
    page.get_by_label("Leg", exact=True).select_option("left")
    page.get_by_label("Affected by lymphoedema").select_option("true")
    page.wait_for_timeout(600)
    page.get_by_role("button", name="Upload and analyse").click()
    page.wait_for_url(re.compile(r"/recordings/\d+\?run=\d+$"), timeout=60_000)


def test_the_analysis_page_speaks_in_clinical_words(page, live_server, tmp_path):
    log_in(page, "clinician")
    upload_case(page, tmp_path, STEP_AND_DRIFT)
    headline = page.locator(".headline").first
    shown = headline.inner_text()
    assert "Tissue stiffness (shear modulus μ)" in shown
    assert "Fluid mobility (permeability k)" in shown
    assert "measurement noise only:" in shown and "total:" in shown
    assert "with the paper's M = 0.300" in shown
    assert "The total interval is set mostly by" in shown
    findings = page.locator("ul.findings").inner_text()
    assert "Sudden step in the circumference" in findings
    assert re.search(r"at \d+ min \d\d s into the recording; size [+-]\d\.\d\d mm", findings)
    assert "Gauge drift" in findings and "mm/min" in findings
    table = page.locator("table.cycles thead").inner_text()
    assert "Fast (undrained) drop from the start of the test (mm)" in table
    assert "Fast drop from this hold's own baseline (mm)" in table
    assert "ΔC" not in table
    # the equations are there, folded away until asked for
    symbols = page.locator("details.symbols").first
    assert "eq. 21" not in symbols.inner_text()
    symbols.locator("summary").click()
    assert "eq. 21" in symbols.inner_text()
    screenshot(page, "analysis-in-words")
