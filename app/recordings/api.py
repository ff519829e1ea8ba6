"""Recordings API: upload, read, raw bytes and re-analysis."""

from __future__ import annotations

from typing import Annotated
from urllib.parse import quote

from fastapi import APIRouter, Depends, File, Form, Query, Response, UploadFile

from app.analysis.schemas import AnalysisRunRead, AnalysisRunSummary
from app.auth.deps import AdminUser, ClinicalUser, ClinicianUser
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.core.schemas import EntityId, text
from app.jobs.dispatcher import Dispatcher, request_dispatcher
from app.recordings import service
from app.recordings.models import ChamberTest, Limb
from app.recordings.schemas import (
    ReanalyseRequest,
    RecordingRead,
    RecordingUpdate,
    UploadAccepted,
)
from app.recordings.storage import RawFileStore
from app.recordings.upload_limit import SizeLimitedRoute
from app.recordings.upload_slots import UploadSlot

# Every route here is size-limited; only the upload carries a body of any size.
router = APIRouter(tags=["recordings"], route_class=SizeLimitedRoute)

DispatcherDep = Annotated[Dispatcher, Depends(request_dispatcher)]
FormMm = Annotated[float | None, Form(description="millimetres")]


@router.post(
    "/visits/{visit_id}/recordings",
    status_code=202,
    response_model=UploadAccepted,
    summary="Upload a chamber-test recording and queue its analysis",
    responses={
        409: {"description": "The visit already has this file (code duplicate_recording)"},
        413: {"description": "The file exceeds the upload limit"},
        507: {"description": "The recordings store cannot be written (disk full, read-only)"},
    },
)
def upload_recording(
    visit_id: EntityId,
    _slot: UploadSlot,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
    file: Annotated[UploadFile, File(description="CSV, TSV, TXT or XLSX export")],
    limb: Annotated[Limb, Form()],
    affected: Annotated[bool, Form()],
    circumference_mm: FormMm = None,
    re_mm: FormMm = None,
    r0_mm: FormMm = None,
    thickness_mm: FormMm = None,
    b_mm: FormMm = None,
    chamber_width_mm: FormMm = None,
    test: Annotated[ChamberTest | None, Form()] = None,
    m: Annotated[float | None, Form(description="calibration constant M")] = None,
    pressures: Annotated[text(200) | None, Form(description='mmHg, e.g. "50,80,100"')] = None,
    gauge_site_cm: Annotated[
        float | None, Form(ge=0, le=100, allow_inf_nan=False, description="cm above the malleolus")
    ] = None,
    map: Annotated[text(500) | None, Form(description="column mapping, as --map")] = None,
    allow_duplicate: Annotated[
        bool, Form(description="store it even if this visit already has the same file")
    ] = False,
) -> UploadAccepted:
    parameters = service.upload_parameters(
        pressures=pressures,
        circumference_mm=circumference_mm,
        re_mm=re_mm,
        r0_mm=r0_mm,
        thickness_mm=thickness_mm,
        b_mm=b_mm,
        chamber_width_mm=chamber_width_mm,
        test=test,
        m=m,
    )
    upload = service.Upload(
        data=file.file.read(),
        filename=service.clean_filename(file.filename),
        limb=limb,
        affected=affected,
        parameters=parameters,
        column_map=map or None,
        gauge_site_cm=gauge_site_cm,
        allow_duplicate=allow_duplicate,
    )
    recording, run = service.create_recording(
        session=session,
        store=RawFileStore(settings.data_dir),
        visit_id=visit_id,
        upload=upload,
        actor=user,
    )
    dispatcher.dispatch([run.id])
    return UploadAccepted(
        recording_id=recording.id,
        analysis_run_id=run.id,
        status=run.status,
        warnings=recording.warnings,
    )


@router.get("/visits/{visit_id}/recordings", response_model=list[RecordingRead])
def list_recordings(
    visit_id: EntityId,
    user: ClinicalUser,
    session: SessionDep,
    limb: Annotated[Limb | None, Query()] = None,
) -> list[RecordingRead]:
    recordings = service.list_recordings(session=session, visit_id=visit_id, user=user, limb=limb)
    return [RecordingRead.model_validate(recording) for recording in recordings]


@router.patch("/recordings/{recording_id}", response_model=RecordingRead)
def update_recording(
    recording_id: EntityId, data: RecordingUpdate, user: ClinicianUser, session: SessionDep
) -> RecordingRead:
    recording = service.update_recording(
        session=session, recording_id=recording_id, data=data, actor=user
    )
    return RecordingRead.model_validate(recording)


@router.delete("/recordings/{recording_id}", status_code=204)
def delete_recording(
    recording_id: EntityId, admin: AdminUser, session: SessionDep, settings: SettingsDep
) -> Response:
    service.delete_recording(
        session=session,
        store=RawFileStore(settings.data_dir),
        recording_id=recording_id,
        actor=admin,
    )
    return Response(status_code=204)


@router.get("/recordings/{recording_id}", response_model=RecordingRead)
def read_recording(
    recording_id: EntityId, user: ClinicalUser, session: SessionDep
) -> RecordingRead:
    recording, history = service.view_recording(
        session=session, recording_id=recording_id, user=user
    )
    read = RecordingRead.model_validate(recording)
    read.runs = [AnalysisRunSummary.model_validate(run) for run in history]
    return read


@router.get(
    "/recordings/{recording_id}/raw",
    response_class=Response,
    responses={200: {"content": {"application/octet-stream": {}}}},
    summary="The original uploaded bytes, unchanged",
)
def read_raw(
    recording_id: EntityId, user: ClinicalUser, session: SessionDep, settings: SettingsDep
) -> Response:
    recording, data = service.download_raw(
        session=session,
        store=RawFileStore(settings.data_dir),
        recording_id=recording_id,
        user=user,
    )
    filename = quote(recording.original_filename)
    return Response(
        content=data,
        media_type="application/octet-stream",
        headers={
            "Content-Disposition": f"attachment; filename*=UTF-8''{filename}",
            "X-Content-SHA256": recording.sha256,
        },
    )


@router.post(
    "/recordings/{recording_id}/reanalyse",
    status_code=202,
    response_model=AnalysisRunRead,
    summary="Queue a new analysis of a recording; earlier runs are kept",
)
def reanalyse_recording(
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    dispatcher: DispatcherDep,
    request: ReanalyseRequest | None = None,
) -> AnalysisRunRead:
    run = service.reanalyse(
        session=session,
        recording_id=recording_id,
        request=request or ReanalyseRequest(),
        user=user,
    )
    dispatcher.dispatch([run.id])
    return AnalysisRunRead.model_validate(run)
