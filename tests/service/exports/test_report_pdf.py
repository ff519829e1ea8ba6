"""The report for the patient record: one A4 page of PDF with what a clinician needs."""

from __future__ import annotations

import io

from pypdf import PdfReader
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.exports import report_pdf
from app.main import API_PREFIX
from tests.service.exports.conftest import MeasuredCourse

A4_POINTS = (595.28, 841.89)


def report(course: MeasuredCourse, recording_id: int, role: str) -> tuple[PdfReader, str]:
    response = course.clinic.client.get(
        f"{API_PREFIX}/recordings/{recording_id}/report.pdf",
        headers=course.clinic.headers(role),
    )
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/pdf"
    assert "attachment" in response.headers["content-disposition"]
    reader = PdfReader(io.BytesIO(response.content))
    # Words the layout wrapped are joined again: lines are not what is checked.
    text = " ".join(page.extract_text() for page in reader.pages)
    return reader, " ".join(text.split())


def test_the_report_is_one_a4_page_with_what_the_record_needs(
    measured_course: MeasuredCourse,
) -> None:
    course = measured_course
    recording_id = course.recordings[(1, "left")]
    reader, text = report(course, recording_id, "clinician")
    assert len(reader.pages) == 1
    box = reader.pages[0].mediabox
    assert (round(float(box.width), 1), round(float(box.height), 1)) == (595.3, 841.9)

    patient = course.patient
    clinician = course.clinic.accounts["clinician"].user
    for expected in (
        "chamberlab clinic",  # the default CHAMBERLAB_CLINIC_NAME
        "Chamber test of the left leg (affected)",
        patient.name,  # printed whole, beyond Latin-1
        patient.hospital_number,
        "1961-05-17",
        patient.study_code,
        "2026-03-16",  # the visit
        f"UTC by {clinician.name}",
        "Tissue stiffness (shear modulus μ)",
        "Fluid mobility (permeability k)",
        "95 % interval",
        "since the leg's first measured visit",
        "Other leg, same visit right leg (not affected)",
        "affected ÷ unaffected",
        "Course of the left leg",
        "(this visit)",
        "Findings",
        "Signature:",
        "Analysis version: chamberlab estimator",
    ):
        assert expected in text, expected
    for jargon in ("eq.", "METHOD.md", "μ_", "k_m2"):
        assert jargon not in text

    with session_factory(course.clinic.settings.database_url)() as session:
        printed = session.scalars(
            select(AuditEvent).where(
                AuditEvent.entity_type == "report",
                AuditEvent.action == "export",
                AuditEvent.entity_id == str(recording_id),
            )
        ).all()
    assert [(e.actor_id, e.entity_type, e.patient_id) for e in printed] == [
        (clinician.id, "report", patient.id)
    ]


def test_an_admin_prints_no_report(measured_course: MeasuredCourse) -> None:
    # The report dates the visit, which the admins' pseudonymous view never shows.
    course = measured_course
    refused = course.clinic.client.get(
        f"{API_PREFIX}/recordings/{course.recordings[(0, 'right')]}/report.pdf",
        headers=course.clinic.headers("admin"),
    )
    assert refused.status_code == 403


def test_without_dejavu_the_report_spells_out_what_helvetica_lacks(
    measured_course: MeasuredCourse, monkeypatch, tmp_path
) -> None:
    # A machine without Debian's fonts-dejavu-core: the PDF's built-in Helvetica (Latin-1).
    monkeypatch.setattr(report_pdf, "FONT_FILES", {"": tmp_path / "absent.ttf"})
    reader, text = report(measured_course, measured_course.recordings[(1, "left")], "clinician")
    assert len(reader.pages) == 1
    assert "Tissue stiffness (shear modulus µ)" in text  # the micro sign, Latin-1's μ
    assert "10^-1" in text  # k's exponent spelt out
    assert "Zoë ?ukasiewicz" in text  # ë is Latin-1; Ł is not
