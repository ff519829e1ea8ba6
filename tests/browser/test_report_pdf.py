"""A clinician downloads the report for the patient record from the printable page."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from pypdf import PdfReader

from tests.browser.conftest import LiveServer, log_in, screenshot
from tests.browser.pages import open_patient, wait_for_analyses

# Written here in SQL of its own: DEMO-001's recordings with a succeeded run.
ANALYSED_SQL = """
SELECT recording.id FROM recording
JOIN visit ON visit.id = recording.visit_id
JOIN patient ON patient.id = visit.patient_id
WHERE patient.study_code = 'DEMO-001' AND recording.affected
  AND EXISTS (SELECT 1 FROM analysis_run AS run
              WHERE run.recording_id = recording.id AND run.status = 'succeeded')
ORDER BY visit.visit_at DESC
"""


def test_the_report_pdf_downloads_as_one_page(
    page, live_server: LiveServer, tmp_path: Path
) -> None:
    log_in(page, "clinician")
    wait_for_analyses(page, open_patient(page, "DEMO-001"))
    database = live_server.database_url.removeprefix("sqlite:///")
    with sqlite3.connect(database) as connection:
        recording_id = connection.execute(ANALYSED_SQL).fetchone()[0]
    page.goto(f"/recordings/{recording_id}/report")
    with page.expect_download() as download:
        page.get_by_role("link", name="Download the report for the patient record (PDF)").click()
    saved = tmp_path / download.value.suggested_filename
    download.value.save_as(saved)
    assert saved.name.endswith(".pdf") and "DEMO-001" in saved.name
    reader = PdfReader(saved)
    assert len(reader.pages) == 1
    text = " ".join(reader.pages[0].extract_text().split())
    for expected in (
        "Alice Example",
        "Demo Clinician",
        "Tissue stiffness (shear modulus μ)",
        "Fluid mobility (permeability k)",
        "Signature:",
    ):
        assert expected in text
    screenshot(page, "report-with-pdf-link")
