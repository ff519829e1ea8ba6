"""Pages of the recordings domain: the upload (with its preview) and the analysis progress.

The upload goes through the same service as the API (``create_recording``: the
file is parsed first, and nothing is stored when it cannot be read); the preview
parses the file the same way and stores nothing. Every route is size-limited like
the API's upload.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.datastructures import FormData, UploadFile

from app.analysis.models import AnalysisRun, RunStatus
from app.analysis.service import runs_of_recording
from app.auth.deps import ClinicalUser, ClinicianUser
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.core.errors import NotFoundError, UnprocessableError
from app.core.schemas import EntityId
from app.jobs.dispatcher import Dispatcher, request_dispatcher
from app.patients.models import Patient
from app.patients.service import get_patient
from app.recordings import service
from app.recordings.preview import PreviewError, preview_recording
from app.recordings.storage import RawFileStore
from app.recordings.upload_form import UploadFields, read_parameters, read_upload, typed_values
from app.recordings.upload_limit import SizeLimitedRoute
from app.recordings.upload_slots import UploadSlot
from app.users.models import User
from app.visits.models import Visit
from app.visits.service import get_visit, view_visit
from app.web.charts import figure_json
from app.web.templates import render
from estimator.analysis import AnalysisParams

router = APIRouter(include_in_schema=False, route_class=SizeLimitedRoute)

DispatcherDep = Annotated[Dispatcher, Depends(request_dispatcher)]
FINISHED = {RunStatus.SUCCEEDED.value, RunStatus.FAILED.value}


async def submitted_form(request: Request) -> FormData:
    """The posted form (Starlette caches it: the CSRF check has usually read it already)."""
    return await request.form()


FormDep = Annotated[FormData, Depends(submitted_form)]


def wants_json(request: Request) -> bool:
    """The page's script asks for JSON; a plain form post gets HTML and redirects."""
    return "application/json" in request.headers.get("accept", "")


def uploaded_file(form: FormData) -> UploadFile | None:
    file = form.get("file")
    return file if isinstance(file, UploadFile) and file.filename else None


def patient_of(session, visit: Visit, user: User) -> Patient:
    return get_patient(session=session, patient_id=visit.patient_id, user=user)


def upload_page(
    request: Request,
    *,
    session,
    visit: Visit,
    user: User,
    values: dict[str, str],
    errors: dict[str, str],
    duplicate_of: int | None = None,
    status_code: int = 200,
) -> HTMLResponse:
    return render(
        request,
        "recordings/upload.html",
        duplicate_of=duplicate_of,
        user=user,
        status_code=status_code,
        nav="patients",
        visit=visit,
        patient=patient_of(session, visit, user),
        values=values,
        errors=errors,
        m_range=AnalysisParams().m_range,
    )


@router.get("/visits/{visit_id}/upload", response_class=HTMLResponse)
def upload_form(
    request: Request, visit_id: EntityId, user: ClinicianUser, session: SessionDep
) -> HTMLResponse:
    visit = view_visit(session=session, visit_id=visit_id, user=user)
    values = typed_values({})
    values.update(b_mm="30", chamber_width_mm="90", m="0.3", test="two-chamber")
    return upload_page(request, session=session, visit=visit, user=user, values=values, errors={})


@router.post("/visits/{visit_id}/upload/preview")
def preview_upload(
    visit_id: EntityId, form: FormDep, _slot: UploadSlot, user: ClinicianUser, session: SessionDep
) -> Response:
    """The parsed signal and its cycles as JSON, and the fields' problems; stores nothing."""
    get_visit(session=session, visit_id=visit_id, user=user)
    fields = read_parameters(form)
    answer: dict[str, Any] = {"fields": fields.errors, "preview": None, "error": None}
    file = uploaded_file(form)
    status = 200
    if file is not None:
        try:
            answer["preview"] = preview_recording(
                file.file.read(),
                filename=service.clean_filename(file.filename),
                column_map=typed_values(form)["map"] or None,
                initial_circumference_mm=fields.initial_circumference_mm,
                pressures_mmhg=fields.pressures_mmhg,
            )
        except PreviewError as error:
            answer["error"] = str(error)
            status = 422
    return Response(str(figure_json(answer)), status_code=status, media_type="application/json")


@router.post("/visits/{visit_id}/upload")
def upload(
    request: Request,
    visit_id: EntityId,
    form: FormDep,
    _slot: UploadSlot,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
) -> Response:
    """Store the file and queue its analysis (303 to the progress page, or JSON for the
    page's script); a form with problems comes back with them, and nothing is stored."""
    visit = view_visit(session=session, visit_id=visit_id, user=user)
    fields = read_upload(form)
    file = uploaded_file(form)
    if file is None:
        fields.errors["file"] = "Choose the recording file (CSV, TSV, TXT or XLSX)."
    if not fields.errors:
        try:
            recording, run = service.create_recording(
                session=session,
                store=RawFileStore(settings.data_dir),
                visit_id=visit.id,
                upload=upload_of(fields, file),
                actor=user,
            )
        except UnprocessableError as error:
            fields.errors["file"] = error.message
        except service.DuplicateRecordingError as duplicate:
            existing = duplicate.existing_recording_id
            fields.errors["file"] = (
                f"This visit already has this very file (recording {existing}). "
                "Tick “Store a second copy” below to upload it again anyway."
            )
            return refused_upload(
                request,
                session=session,
                visit=visit,
                user=user,
                fields=fields,
                duplicate_of=existing,
            )
    if fields.errors:
        return refused_upload(request, session=session, visit=visit, user=user, fields=fields)
    dispatcher.dispatch([run.id])
    progress = f"/recordings/{recording.id}/progress?run={run.id}"
    if wants_json(request):
        return JSONResponse(
            {
                "recording_id": recording.id,
                "analysis_run_id": run.id,
                "progress_url": progress,
                "status_url": status_url(recording.id, run.id),
                "analysis_url": f"/recordings/{recording.id}?run={run.id}",
            },
            status_code=201,
        )
    return RedirectResponse(progress, status_code=303)


def upload_of(fields: UploadFields, file: UploadFile) -> service.Upload:
    assert fields.parameters and fields.limb and fields.affected is not None
    return service.Upload(
        data=file.file.read(),
        filename=service.clean_filename(file.filename),
        limb=fields.limb,
        affected=fields.affected,
        parameters=fields.parameters,
        column_map=fields.column_map,
        gauge_site_cm=fields.gauge_site_cm,
        allow_duplicate=fields.allow_duplicate,
    )


def refused_upload(
    request: Request,
    *,
    session,
    visit: Visit,
    user: User,
    fields: UploadFields,
    duplicate_of: int | None = None,
) -> Response:
    """The form again with its problems; for a file the visit already has, the question
    whether to store a second copy (409: nothing was stored)."""
    status = 409 if duplicate_of is not None else 422
    if wants_json(request):
        return JSONResponse(
            {"fields": fields.errors, "duplicate_of": duplicate_of}, status_code=status
        )
    return upload_page(
        request,
        session=session,
        visit=visit,
        user=user,
        values=fields.values,
        errors=fields.errors,
        duplicate_of=duplicate_of,
        status_code=status,
    )


def status_url(recording_id: int, run_id: int) -> str:
    return f"/recordings/{recording_id}/runs/{run_id}/status"


def chosen_run(history: list[AnalysisRun], run_id: int | None) -> AnalysisRun:
    """The run asked for (the newest when none is named); 404 when it is not of this recording."""
    if not history:
        raise NotFoundError("this recording has no analysis run")
    if run_id is None:
        return history[0]
    for run in history:
        if run.id == run_id:
            return run
    raise NotFoundError(f"analysis run {run_id} is not a run of this recording")


@router.get("/recordings/{recording_id}/progress", response_class=HTMLResponse)
def progress_page(
    request: Request,
    recording_id: EntityId,
    user: ClinicalUser,
    session: SessionDep,
    run: int | None = None,
) -> Response:
    """The run's progress; once it has succeeded, its analysis page."""
    recording, history = service.view_recording(
        session=session, recording_id=recording_id, user=user
    )
    shown = chosen_run(history, run)
    if shown.status == RunStatus.SUCCEEDED.value:
        return RedirectResponse(f"/recordings/{recording.id}?run={shown.id}", status_code=303)
    visit = recording.visit
    return render(
        request,
        "recordings/progress.html",
        user=user,
        nav="patients",
        recording=recording,
        visit=visit,
        patient=patient_of(session, visit, user),
        run=shown,
        status_url=status_url(recording.id, shown.id),
        analysis_url=f"/recordings/{recording.id}?run={shown.id}",
    )


@router.get("/recordings/{recording_id}/runs/{run_id}/status")
def run_status(
    recording_id: EntityId, run_id: EntityId, user: ClinicalUser, session: SessionDep
) -> JSONResponse:
    """What the progress bar polls: status, progress and error of one run (no clinical
    numbers, so polling it writes no audit rows; the pages it leads to are audited)."""
    recording, _ = service.get_recording(session=session, recording_id=recording_id, user=user)
    shown = chosen_run(runs_of_recording(session=session, recording_id=recording.id), run_id)
    return JSONResponse(
        {
            "status": shown.status,
            "progress": shown.progress,
            "error": shown.error,
            "finished": shown.status in FINISHED,
        }
    )
