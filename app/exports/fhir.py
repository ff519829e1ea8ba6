"""FHIR R4 for the hospital's record: a recording's DiagnosticReport (its PDF and the
Observations of μ and k) and a patient's Bundle of reported results.

Built as plain JSON (the tests validate it with ``fhir.resources``' R4B models). There is
no LOINC code for a tissue's shear modulus or permeability: those codes are chamberlab's
own (``CODE_SYSTEM``). The body sites are SNOMED CT's lower-limb structures; units UCUM.
An identifying patient resource only for clinical roles, otherwise the study code alone.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.analysis.reported import reported_run_id
from app.analysis.result import StoredAnalysis
from app.audit.service import record_event
from app.core.db import utcnow
from app.exports.report import RecordingReport
from app.identity.models import User
from app.patients.models import Patient
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.visits.models import Visit

JSON = dict[str, Any]

CODE_SYSTEM = "urn:chamberlab:fhir:CodeSystem:chamber-test"
IDENTIFIER_SYSTEM = "urn:chamberlab:fhir:identifier"
SNOMED = "http://snomed.info/sct"
UCUM = "http://unitsofmeasure.org"
OBSERVATION_CATEGORY = "http://terminology.hl7.org/CodeSystem/observation-category"
DATA_ABSENT = "http://terminology.hl7.org/CodeSystem/data-absent-reason"

# SNOMED CT International: 32153003 |Structure of left lower limb|, 62175007 |Structure
# of right lower limb| (both under 61685007 |Lower limb structure|).
BODY_SITES = {
    "left": ("32153003", "Structure of left lower limb (body structure)"),
    "right": ("62175007", "Structure of right lower limb (body structure)"),
}
REPORT_CODE = ("chamber-test", "Pneumatic chamber test of the lower limb")
MU = ("shear-modulus", "Tissue stiffness (shear modulus μ)", "kPa")
K = ("permeability", "Fluid mobility (hydraulic permeability k)", "m2")
CI_LOW = ("ci95-low", "Lower end of the 95 % interval")
CI_HIGH = ("ci95-high", "Upper end of the 95 % interval")
MU_METHOD = (
    "tube-model",
    "Neo-Hookean tube model of the undrained drop of limb circumference under the cuff",
)
K_METHOD = (
    "squeeze-model",
    "Darcy squeeze model of the drained creep while the cuff pressure is held",
)
DEVICE_TEXT = "Pneumatic chamber (9 cm cuff) with a strain gauge around the leg"


def coding(system: str, code: str, display: str) -> JSON:
    return {"system": system, "code": code, "display": display}


def concept(system: str, code: str, display: str) -> JSON:
    return {"coding": [coding(system, code, display)], "text": display}


def own(code: str, display: str) -> JSON:
    return concept(CODE_SYSTEM, code, display)


def quantity(value: float, unit: str) -> JSON:
    return {"value": value, "unit": unit, "system": UCUM, "code": unit}


def instant(moment: datetime) -> str:
    """With its offset, as FHIR requires of a time (SQLite hands back UTC without one)."""
    return (moment if moment.tzinfo else moment.replace(tzinfo=UTC)).isoformat()


@dataclass(frozen=True)
class Measured:
    """One recording's reported run, as the FHIR resources need it."""

    recording: Recording
    visit: Visit
    run: AnalysisRun
    stored: StoredAnalysis
    performer: str | None


def patient_resource(patient: Patient, *, identified: bool, resource_id: str) -> JSON:
    resource: JSON = {
        "resourceType": "Patient",
        "id": resource_id,
        "identifier": [{"system": f"{IDENTIFIER_SYSTEM}:study-code", "value": patient.study_code}],
    }
    if identified:
        if patient.hospital_number:
            resource["identifier"].append(
                {
                    "type": concept(
                        "http://terminology.hl7.org/CodeSystem/v2-0203",
                        "MR",
                        "Medical record number",
                    ),
                    "system": f"{IDENTIFIER_SYSTEM}:hospital-number",
                    "value": patient.hospital_number,
                }
            )
        resource["name"] = [{"text": patient.name}]
        if patient.date_of_birth:
            resource["birthDate"] = patient.date_of_birth.isoformat()
    return resource


def device_resource(resource_id: str, version: str | None) -> JSON:
    resource: JSON = {
        "resourceType": "Device",
        "id": resource_id,
        "type": own("pneumatic-chamber", DEVICE_TEXT),
    }
    if version:
        resource["version"] = [{"type": {"text": "chamberlab estimator"}, "value": version}]
    return resource


def practitioner_resource(resource_id: str, name: str) -> JSON:
    return {"resourceType": "Practitioner", "id": resource_id, "name": [{"text": name}]}


def observation(
    *,
    resource_id: str,
    what: tuple[str, str, str],
    method: tuple[str, str],
    value: float | None,
    interval: tuple[float, float] | None,
    absent_reason: str | None,
    measured: Measured,
    refs: dict[str, str],
) -> JSON:
    code, display, unit = what
    limb_code, limb_display = BODY_SITES[measured.recording.limb]
    resource: JSON = {
        "resourceType": "Observation",
        "id": resource_id,
        "status": "final",
        "category": [concept(OBSERVATION_CATEGORY, "exam", "Exam")],
        "code": own(code, display),
        "subject": {"reference": refs["patient"]},
        "effectiveDateTime": instant(measured.visit.visit_at),
        "bodySite": concept(SNOMED, limb_code, limb_display),
        "method": own(*method),
        "device": {"reference": refs["device"]},
    }
    if "performer" in refs:
        resource["performer"] = [{"reference": refs["performer"]}]
    if value is None:
        resource["dataAbsentReason"] = {
            "coding": [coding(DATA_ABSENT, "unknown", "Unknown")],
            "text": f"not determinable: {absent_reason}" if absent_reason else "not determinable",
        }
    else:
        resource["valueQuantity"] = quantity(value, unit)
    if value is not None and interval is not None:
        resource["component"] = [
            {"code": own(*CI_LOW), "valueQuantity": quantity(interval[0], unit)},
            {"code": own(*CI_HIGH), "valueQuantity": quantity(interval[1], unit)},
        ]
    findings = list(measured.stored.warnings) + [
        flag for cycle in measured.stored.cycles for flag in cycle.flags
    ]
    if findings:
        resource["note"] = [{"text": finding} for finding in findings]
    return resource


def observations(measured: Measured, refs: dict[str, str], prefix: str) -> list[JSON]:
    found = measured.stored.result
    return [
        observation(
            resource_id=f"{prefix}mu",
            what=MU,
            method=MU_METHOD,
            value=found.mu_kpa,
            interval=found.mu_kpa_ci95,
            absent_reason=None,
            measured=measured,
            refs=refs,
        ),
        observation(
            resource_id=f"{prefix}k",
            what=K,
            method=K_METHOD,
            value=found.k_m2,
            interval=found.k_m2_ci95,
            absent_reason=found.k_reason,
            measured=measured,
            refs=refs,
        ),
    ]


def diagnostic_report(
    measured: Measured,
    refs: dict[str, str],
    result_refs: list[str],
    *,
    resource_id: str,
    pdf: bytes | None = None,
) -> JSON:
    resource: JSON = {
        "resourceType": "DiagnosticReport",
        "id": resource_id,
        "status": "final",
        "code": own(*REPORT_CODE),
        "subject": {"reference": refs["patient"]},
        "effectiveDateTime": instant(measured.visit.visit_at),
        "issued": instant(measured.run.finished_at or utcnow()),
        "result": [{"reference": ref} for ref in result_refs],
        "conclusion": (
            f"{measured.recording.limb} leg "
            f"({'affected' if measured.recording.affected else 'not affected'}); "
            f"chamberlab estimator {measured.run.estimator_version or 'unknown'}, "
            f"analysis run {measured.run.id}"
        ),
    }
    if "performer" in refs:
        resource["performer"] = [{"reference": refs["performer"]}]
    if pdf is not None:
        resource["presentedForm"] = [
            {
                "contentType": "application/pdf",
                "language": "en",
                "data": base64.b64encode(pdf).decode("ascii"),
                "title": "Chamber test report",
            }
        ]
    return resource


def recording_fhir(*, session: Session, report: RecordingReport, pdf: bytes, user: User) -> JSON:
    """The DiagnosticReport of one recording with its PDF; its patient, device, performer
    and Observations contained. The export is audited."""
    measured = Measured(
        report.recording,
        report.visit,
        report.run,
        report.stored,
        performer_of(session, report.recording),
    )
    refs = {"patient": "#patient", "device": "#device"}
    contained = [
        patient_resource(report.patient, identified=report.identified, resource_id="patient"),
        device_resource("device", report.run.estimator_version),
    ]
    if measured.performer:
        refs["performer"] = "#performer"
        contained.append(practitioner_resource("performer", measured.performer))
    found = observations(measured, refs, prefix="")
    resource = diagnostic_report(
        measured,
        refs,
        [f"#{o['id']}" for o in found],
        resource_id=f"recording-{report.recording.id}",
        pdf=pdf,
    )
    resource["contained"] = contained + found
    audit_fhir(session, user, "fhir_diagnostic_report", report.recording.id, report.patient.id)
    return resource


def performer_of(session: Session, recording: Recording) -> str | None:
    if recording.uploaded_by_id is None:
        return None
    uploader = session.get(User, recording.uploaded_by_id)
    return uploader.name if uploader else None


def audit_fhir(session: Session, user: User, what: str, entity_id: int, patient_id: int) -> None:
    record_event(
        session,
        actor=user,
        action="export",
        entity_type=what,
        entity_id=entity_id,
        patient_id=patient_id,
        detail="FHIR R4",
    )
    session.commit()


def reported_results(session: Session, patient_id: int) -> list[Measured]:
    """Every recording of the patient with a reported run, in visit order."""
    rows = session.execute(
        select(Recording, Visit, AnalysisRun)
        .join(Visit, Visit.id == Recording.visit_id)
        .join(AnalysisRun, AnalysisRun.id == reported_run_id(Recording.id))
        .where(Visit.patient_id == patient_id)
        .order_by(Visit.visit_at, Recording.id)
    ).all()
    results = []
    for recording, visit, run in rows:
        stored = StoredAnalysis.read(run.result)
        if stored is not None:
            results.append(
                Measured(recording, visit, run, stored, performer_of(session, recording))
            )
    return results


def entry(resource: JSON) -> JSON:
    return {
        "fullUrl": f"urn:chamberlab:{resource['resourceType']}:{resource['id']}",
        "resource": resource,
    }


def patient_fhir(*, session: Session, patient_id: int, user: User) -> JSON:
    """A collection Bundle: the patient, and per recording with a reported run its
    DiagnosticReport (without the PDF) and Observations of μ and k. Audited."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    patient_entry = entry(
        patient_resource(patient, identified=user.is_clinical, resource_id=f"patient-{patient.id}")
    )
    entries = [patient_entry]
    practitioners: dict[str, JSON] = {}
    for measured in reported_results(session, patient.id):
        prefix = f"recording-{measured.recording.id}-"
        device = entry(device_resource(f"{prefix}device", measured.run.estimator_version))
        refs = {"patient": patient_entry["fullUrl"], "device": device["fullUrl"]}
        if measured.performer:
            key = measured.performer
            if key not in practitioners:
                practitioners[key] = entry(
                    practitioner_resource(f"practitioner-{len(practitioners) + 1}", key)
                )
            refs["performer"] = practitioners[key]["fullUrl"]
        found = [entry(o) for o in observations(measured, refs, prefix)]
        report = entry(
            diagnostic_report(
                measured, refs, [e["fullUrl"] for e in found], resource_id=f"{prefix}report"
            )
        )
        entries += [report, *found, device]
    entries += practitioners.values()
    audit_fhir(session, user, "fhir_bundle", patient.id, patient.id)
    return {
        "resourceType": "Bundle",
        "id": f"patient-{patient.id}-results",
        "type": "collection",
        "timestamp": instant(utcnow()),
        "entry": entries,
    }
