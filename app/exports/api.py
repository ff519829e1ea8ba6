"""Export API: the pseudonymous cohort CSV and its data dictionary (admins only), and a
recording's report for the patient record (PDF)."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, date, datetime, time
from typing import Annotated, Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse, Response, StreamingResponse

from app.core.db import session_factory
from app.core.deps import SessionDep, SettingsDep
from app.core.schemas import EntityId, Text
from app.exports import redcap
from app.exports.cohort import CohortFilter, audit_export, data_dictionary, stream_cohort
from app.exports.fhir import patient_fhir, recording_fhir
from app.exports.report import gather_report
from app.exports.report_pdf import render_report
from app.identity.deps import AdminUser, ClinicalUser
from app.patients.models import IslStage

router = APIRouter(tags=["exports"])

CSV_MEDIA_TYPE = "text/csv; charset=utf-8"
CSV_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/csv": {}}, "description": "CSV, streamed"}
}


def at(day: date | None, moment: time) -> datetime | None:
    return None if day is None else datetime.combine(day, moment, tzinfo=UTC)


def csv_response(lines: Iterator[str | bytes], filename: str) -> StreamingResponse:
    return StreamingResponse(
        lines,
        media_type=CSV_MEDIA_TYPE,
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


@router.get(
    "/exports/cohort.csv",
    response_class=StreamingResponse,
    responses=CSV_RESPONSE,
    summary="One row per succeeded analysis run, without identifying fields",
)
def export_cohort(
    user: AdminUser,
    session: SessionDep,
    settings: SettingsDep,
    visit_from: date | None = None,
    visit_to: date | None = None,
    diagnosis: Annotated[str, Text(120)] | None = None,
    stage: IslStage | None = None,
    all_runs: bool = False,
) -> StreamingResponse:
    """Visits from ``visit_from`` to ``visit_to`` inclusive (UTC days); by default only the
    run reported for each recording, with ``all_runs`` every succeeded run."""
    filters = CohortFilter(
        visit_from=at(visit_from, time.min),
        visit_to=at(visit_to, time.max),
        diagnosis=diagnosis,
        stage=stage.value if stage else None,
        all_runs=all_runs,
    )
    audit_export(
        session=session,
        user=user,
        detail=(
            f"cohort.csv visit_from={visit_from} visit_to={visit_to} diagnosis={diagnosis!r} "
            f"stage={filters.stage} all_runs={all_runs}"
        ),
    )
    lines = stream_cohort(session_factory(settings.database_url), filters)
    return csv_response(lines, "cohort.csv")


@router.get(
    "/exports/data-dictionary.csv",
    response_class=StreamingResponse,
    responses=CSV_RESPONSE,
    summary="What each column of cohort.csv holds, with its unit",
)
def export_data_dictionary(user: AdminUser) -> StreamingResponse:
    return csv_response(data_dictionary(), "data-dictionary.csv")


PDF_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"application/pdf": {}}, "description": "One A4 page of PDF"}
}


@router.get(
    "/recordings/{recording_id}/report.pdf",
    response_class=Response,
    responses=PDF_RESPONSE,
    summary="The recording's report for the patient record: one A4 page (the print is audited)",
)
def recording_report_pdf(
    recording_id: EntityId, user: ClinicalUser, session: SessionDep, settings: SettingsDep
) -> Response:
    """The reported run's μ and k with their intervals, baseline and other-leg comparisons,
    the leg's course, the findings; for the roles that view the recording (it carries the
    visit's date, which the admins' pseudonymous view never shows)."""
    report = gather_report(
        session=session, recording_id=recording_id, user=user, clinic_name=settings.clinic_name
    )
    filename = f"chamberlab-report-{report.patient.study_code}-recording{recording_id}.pdf"
    return Response(
        render_report(report),
        media_type="application/pdf",
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


FHIR_MEDIA_TYPE = "application/fhir+json"
FHIR_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {"content": {FHIR_MEDIA_TYPE: {}}, "description": "A FHIR R4 resource (JSON)"}
}


@router.get(
    "/recordings/{recording_id}/fhir",
    response_class=JSONResponse,
    responses=FHIR_RESPONSE,
    summary="FHIR R4 DiagnosticReport: the report PDF and the Observations of μ and k",
)
def recording_fhir_report(
    recording_id: EntityId, user: ClinicalUser, session: SessionDep, settings: SettingsDep
) -> JSONResponse:
    """The reported run, for the roles that view the recording (audited)."""
    report = gather_report(
        session=session,
        recording_id=recording_id,
        user=user,
        clinic_name=settings.clinic_name,
        printed=False,
    )
    resource = recording_fhir(session=session, report=report, pdf=render_report(report), user=user)
    return JSONResponse(resource, media_type=FHIR_MEDIA_TYPE)


@router.get(
    "/patients/{patient_id}/fhir",
    response_class=JSONResponse,
    responses=FHIR_RESPONSE,
    summary="FHIR R4 Bundle of the patient's reported results",
)
def patient_fhir_bundle(
    patient_id: EntityId, user: ClinicalUser, session: SessionDep
) -> JSONResponse:
    """Per recording its reported run, for the roles that view recordings (audited)."""
    bundle = patient_fhir(session=session, patient_id=patient_id, user=user)
    return JSONResponse(bundle, media_type=FHIR_MEDIA_TYPE)


@router.get(
    "/exports/redcap.csv",
    response_class=StreamingResponse,
    responses=CSV_RESPONSE,
    summary="The cohort in REDCap's flat import format: one row per patient and visit event",
)
def export_redcap(
    user: AdminUser,
    session: SessionDep,
    settings: SettingsDep,
    dates: redcap.DateMode = redcap.DateMode.NONE,
    visit_from: date | None = None,
    visit_to: date | None = None,
    diagnosis: Annotated[str, Text(120)] | None = None,
    stage: IslStage | None = None,
) -> StreamingResponse:
    """Each leg's reported run; ``dates=date-shifted`` adds the visit dates, shifted per
    patient by a secret 0–364 days (the same in every export), otherwise no dates."""
    filters = CohortFilter(
        visit_from=at(visit_from, time.min),
        visit_to=at(visit_to, time.max),
        diagnosis=diagnosis,
        stage=stage.value if stage else None,
    )
    audit_export(
        session=session,
        user=user,
        detail=(
            f"redcap.csv dates={dates.value} visit_from={visit_from} visit_to={visit_to} "
            f"diagnosis={diagnosis!r} stage={filters.stage}"
        ),
    )
    lines = redcap.redcap_csv(
        session=session,
        filters=filters,
        dates=dates,
        secret_key=settings.secret_key.get_secret_value(),
    )
    return csv_response(lines, "redcap.csv")


@router.get(
    "/exports/redcap-data-dictionary.csv",
    response_class=StreamingResponse,
    responses=CSV_RESPONSE,
    summary="REDCap's data dictionary for redcap.csv, in REDCap's own column layout",
)
def export_redcap_dictionary(user: AdminUser) -> StreamingResponse:
    return csv_response(redcap.data_dictionary(), "redcap-data-dictionary.csv")
