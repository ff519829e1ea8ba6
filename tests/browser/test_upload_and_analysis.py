"""A clinician uploads the demo recording in a real browser: preview, progress, analysis, report.

The patient and the visit are made through the pages first, as a clinician would.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
from sqlalchemy import func, select

from app.analysis.models import AnalysisRun
from app.core.db import session_factory
from app.recordings.models import Recording
from app.web.numbers import format_number, format_permeability
from tests.browser.conftest import log_in, screenshot

A4_TEXT_PX = (688, 1017)  # A4 less the report's 14 mm margins, at 96 px per inch
PSI_FILE = b"time_s,circumference_mm,Pressure (psi)\n" + b"".join(
    f"{i / 10},{560 + (i % 7) / 10},{i % 3}\n".encode() for i in range(400)
)


@pytest.fixture(scope="module")
def demo_recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``chamberlab demo-recording``: the CSV and, beside it, its true parameters."""
    path = tmp_path_factory.mktemp("demo") / "demo.csv"
    subprocess.run(
        [sys.executable, "-m", "app.cli", "demo-recording", str(path)], check=True, timeout=120
    )
    return path, json.loads(path.with_suffix(".params.json").read_text())


def new_visit(page) -> int:
    """A new patient and a visit, made through the pages as a clinician does; the visit's id."""
    page.goto("/patients")
    page.get_by_role("link", name="New patient").click()
    page.get_by_label("Name").fill(f"Browser Upload {uuid.uuid4().hex[:6]}")
    page.get_by_label("Diagnosis").fill("secondary lymphedema")
    page.get_by_label("ISL stage").select_option("II")
    page.get_by_label("Affected side").select_option("left")
    page.get_by_label("Sex").select_option("female")
    page.get_by_role("button", name="Create patient").click()
    page.wait_for_url(re.compile(r".*/patients/\d+$"))
    page.get_by_role("link", name="New visit").click()
    page.get_by_label("Date and time of day").fill("2026-06-01T09:30")
    page.get_by_label("UTC offset").fill("+02:00")
    page.get_by_label("Mode").fill("sequential")
    page.get_by_role("button", name="Create visit").click()
    page.wait_for_url(re.compile(r".*/visits/\d+$"))
    visit_id = int(page.url.rsplit("/", 1)[1])
    page.get_by_role("link", name="Upload recording").click()
    page.wait_for_url(f"**/visits/{visit_id}/upload")
    return visit_id


def stored(live_server) -> tuple[int, int, int]:
    """Recordings, runs and raw files on the live server."""
    with session_factory(live_server.database_url)() as session:
        counts = [
            session.scalar(select(func.count()).select_from(model))
            for model in (Recording, AnalysisRun)
        ]
    raw = live_server.data_dir / "raw"
    return (*counts, len(list(raw.iterdir())) if raw.exists() else 0)


def shaded_holds(page, chart: str) -> int:
    return page.locator(f"{chart} .shapelayer path").count()


def at_width(page, width: int) -> None:
    """Resize the viewport and let the charts follow (plotly redraws on the resize event)."""
    page.set_viewport_size({"width": width, "height": 1024 if width < 1000 else 900})
    page.wait_for_timeout(400)


def wider_than_the_page(page) -> list[str]:
    """The elements that stick out to the right of the viewport (none: no horizontal scroll)."""
    return page.evaluate(
        """() => [...document.querySelectorAll("body *")]
            .filter((e) => e.getBoundingClientRect().right > window.innerWidth + 1
                    && !e.closest(".table-wrap"))
            .slice(0, 5).map((e) => `${e.tagName}.${e.className}`)"""
    )


def test_a_clinician_uploads_the_demo_recording_and_reads_its_analysis(
    page, live_server, demo_recording, tmp_path
):
    csv_path, truth = demo_recording
    cycles = len(truth["parameters"]["pressures_mmhg"])
    log_in(page, "clinician")
    visit_id = new_visit(page)

    page.goto(f"/visits/{visit_id}/upload")
    confirm = page.get_by_role("button", name="Upload and analyse")
    assert confirm.is_disabled()
    page.get_by_label("Drop the exported file here, or choose it").set_input_files(str(csv_path))
    page.wait_for_selector("#preview-chart .main-svg")
    summary = page.locator("[data-preview-summary]")
    assert re.search(rf"Cycles found\s*{cycles}:", summary.inner_text())
    assert shaded_holds(page, "#preview-chart") == cycles
    assert confirm.is_enabled()

    circumference = 2 * math.pi * truth["parameters"]["outer_radius_mm"]
    page.get_by_label("Circumference C₀").fill(f"{circumference:.1f}")
    page.get_by_label("Core radius R₀").fill(str(truth["parameters"]["core_radius_mm"]))
    page.get_by_label("Leg", exact=True).select_option("left")
    page.get_by_label("Affected by lymphoedema").select_option("true")
    page.get_by_label("Gauge site").fill("10")
    page.wait_for_timeout(600)  # the fields' check runs once typing pauses
    assert page.locator("#e-geometry").inner_text() == ""
    screenshot(page, "upload-preview-1280")
    at_width(page, 768)
    assert wider_than_the_page(page) == []
    screenshot(page, "upload-preview-768")
    at_width(page, 1280)

    confirm.click()
    page.wait_for_selector("[data-upload-progress]:not([hidden])")
    screenshot(page, "upload-progress")
    page.wait_for_url(re.compile(r"/recordings/\d+\?run=\d+$"), timeout=60_000)
    recording_id, run_id = map(int, re.findall(r"\d+", page.url.rsplit("/", 1)[1]))
    page.wait_for_selector("#recording-chart .main-svg")
    assert shaded_holds(page, "#recording-chart") == cycles

    run = page.request.get(f"/api/v1/analysis-runs/{run_id}").json()
    assert run["status"] == "succeeded" and run["recording_id"] == recording_id
    metrics = page.locator(".headline .metric .value")
    assert metrics.nth(0).inner_text() == f"{format_number(run['mu_kpa'])} kPa"
    assert metrics.nth(1).inner_text() == f"{format_permeability(run['k_m2'])} m²"
    assert page.locator("table.cycles tbody tr").count() == len(run["result"]["cycles"])
    screenshot(page, "analysis-1280")
    at_width(page, 768)
    assert wider_than_the_page(page) == []
    screenshot(page, "analysis-768")

    raw = page.request.get(f"/api/v1/recordings/{recording_id}/raw")
    assert raw.ok and hashlib.sha256(raw.body()).hexdigest() == raw.headers["x-content-sha256"]
    assert raw.body() == csv_path.read_bytes()

    at_width(page, 1280)
    page.goto(f"/recordings/{recording_id}/report?run={run_id}")
    page.wait_for_selector(".report-chart .main-svg")
    assert shaded_holds(page, ".report-chart") == cycles
    screenshot(page, "report")
    pdf = page.pdf(format="A4", print_background=True)
    (tmp_path / "report.pdf").write_bytes(pdf)
    page.emulate_media(media="print")
    page.set_viewport_size({"width": A4_TEXT_PX[0], "height": A4_TEXT_PX[1]})
    screenshot(page, "report-print")
    assert len(re.findall(rb"/Type\s*/Page[^s]", pdf)) == 1, "the report must print on one page"


def test_a_bad_file_gets_a_clear_message_and_nothing_is_created(page, live_server):
    log_in(page, "clinician")
    visit_id = new_visit(page)
    before = stored(live_server)
    page.goto(f"/visits/{visit_id}/upload")
    page.get_by_label("Drop the exported file here, or choose it").set_input_files(
        {"name": "pressure-in-psi.csv", "mimeType": "text/csv", "buffer": PSI_FILE}
    )
    error = page.locator("[data-preview-error]")
    error.wait_for(state="visible")
    assert "This file cannot be used" in error.inner_text()
    assert "'psi' is not recognised" in error.inner_text()
    assert page.get_by_role("button", name="Upload and analyse").is_disabled()
    screenshot(page, "upload-bad-file")
    assert stored(live_server) == before


def test_without_javascript_the_form_uploads_and_the_progress_page_leads_on(
    browser, live_server, demo_recording
):
    csv_path, truth = demo_recording
    context = browser.new_context(base_url=live_server.base_url, java_script_enabled=False)
    page = context.new_page()
    try:
        log_in(page, "clinician")
        visit_id = new_visit(page)
        page.goto(f"/visits/{visit_id}/upload")
        page.get_by_label("Drop the exported file here, or choose it").set_input_files(
            str(csv_path)
        )
        page.get_by_label("Circumference C₀").fill(f"{2 * math.pi * 90:.1f}")
        page.get_by_label("Core radius R₀").fill(str(truth["parameters"]["core_radius_mm"]))
        page.get_by_label("Leg", exact=True).select_option("right")
        page.get_by_label("Affected by lymphoedema").select_option("false")
        page.get_by_role("button", name="Upload and analyse").click()
        # The progress page refreshes itself until the run has finished, then shows it.
        page.wait_for_url(re.compile(r"/recordings/\d+\?run=\d+$"), timeout=60_000)
        assert page.locator(".headline .metric").count() == 2
    finally:
        context.close()
