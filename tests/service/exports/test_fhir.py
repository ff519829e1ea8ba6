"""FHIR R4 exports, validated with fhir.resources' R4B models (R4B only adds to R4 where
these resources are concerned)."""

from __future__ import annotations

import base64
import io

from fhir.resources.R4B.bundle import Bundle
from fhir.resources.R4B.diagnosticreport import DiagnosticReport
from pypdf import PdfReader
from sqlalchemy import select

from app.analysis.models import AnalysisRun
from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.main import API_PREFIX
from tests.service.exports.conftest import MeasuredCourse

SNOMED = "http://snomed.info/sct"


def fhir(course: MeasuredCourse, path: str, role: str = "clinician") -> dict:
    response = course.clinic.client.get(f"{API_PREFIX}{path}", headers=course.clinic.headers(role))
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("application/fhir+json")
    return response.json()


def test_a_recordings_diagnostic_report(measured_course: MeasuredCourse) -> None:
    course = measured_course
    recording_id = course.recordings[(1, "left")]
    document = fhir(course, f"/recordings/{recording_id}/fhir")
    report = DiagnosticReport.model_validate(document)  # raises on anything not R4(B)
    assert report.status == "final"
    (form,) = report.presentedForm
    assert form.contentType == "application/pdf"
    assert len(PdfReader(io.BytesIO(form.data)).pages) == 1
    assert base64.b64decode(document["presentedForm"][0]["data"]) == form.data

    contained = {resource.id: resource for resource in report.contained}
    assert {ref.reference for ref in report.result} == {"#mu", "#k"}
    patient = contained["patient"]
    assert patient.name[0].text == course.patient.name
    assert patient.birthDate.isoformat() == "1961-05-17"
    assert course.patient.hospital_number in {i.value for i in patient.identifier}
    mu, k = contained["mu"], contained["k"]
    for observation in (mu, k):
        assert observation.subject.reference == "#patient"
        assert observation.device.reference == "#device"
        assert observation.performer[0].reference == "#performer"
        assert observation.effectiveDateTime.isoformat().startswith("2026-03-16T08:15")
        assert (observation.bodySite.coding[0].system, observation.bodySite.coding[0].code) == (
            SNOMED,
            "32153003",  # left lower limb
        )
        assert observation.method.text
    assert (mu.valueQuantity.system, mu.valueQuantity.code) == ("http://unitsofmeasure.org", "kPa")
    low, high = (c.valueQuantity.value for c in mu.component)
    assert low < mu.valueQuantity.value < high
    assert float(mu.valueQuantity.value) == document_run_value(course, recording_id, "mu_kpa")
    if k.valueQuantity is not None:
        assert k.valueQuantity.code == "m2"
    else:
        assert k.dataAbsentReason.text.startswith("not determinable")
    assert contained["performer"].name[0].text == course.clinic.accounts["clinician"].user.name

    with session_factory(course.clinic.settings.database_url)() as session:
        audited = session.scalars(
            select(AuditEvent.entity_type).where(
                AuditEvent.action == "export", AuditEvent.entity_id == str(recording_id)
            )
        ).all()
    assert audited == ["fhir_diagnostic_report"]


def document_run_value(course: MeasuredCourse, recording_id: int, name: str) -> float:
    """The value of the recording's newest succeeded run, read here on its own."""
    with session_factory(course.clinic.settings.database_url)() as session:
        run = session.scalars(
            select(AnalysisRun)
            .where(AnalysisRun.recording_id == recording_id, AnalysisRun.status == "succeeded")
            .order_by(AnalysisRun.id.desc())
        ).first()
    assert run is not None
    return getattr(run, name)


def test_a_patients_bundle_of_reported_results(measured_course: MeasuredCourse) -> None:
    course = measured_course
    document = fhir(course, f"/patients/{course.patient.id}/fhir")
    bundle = Bundle.model_validate(document)
    resources = [e.resource for e in bundle.entry]
    kinds = [r.__resource_type__ for r in resources]
    assert kinds.count("DiagnosticReport") == 4 == len(course.recordings)
    assert kinds.count("Observation") == 8
    urls = {e.fullUrl for e in bundle.entry}
    observations = [r for r in resources if r.__resource_type__ == "Observation"]
    for observation in observations:
        assert observation.subject.reference in urls
        assert observation.device.reference in urls
    sites = {o.bodySite.coding[0].code for o in observations}
    assert sites == {"32153003", "62175007"}
    mus = [o for o in observations if o.code.coding[0].code == "shear-modulus"]
    assert len(mus) == 4 and all(o.valueQuantity.unit == "kPa" for o in mus)


def test_an_admin_gets_no_fhir_export(measured_course: MeasuredCourse) -> None:
    # It carries the visit's date and the report, which the pseudonymous view never shows.
    course = measured_course
    recording_id = course.recordings[(0, "left")]
    for path in (f"/recordings/{recording_id}/fhir", f"/patients/{course.patient.id}/fhir"):
        refused = course.clinic.client.get(
            API_PREFIX + path, headers=course.clinic.headers("admin")
        )
        assert refused.status_code == 403
