"""Pages of the analysis domain: a recording's analysis, its printable report, re-analysis.

Both pages go through the audited reads (``view_recording`` for the recording and
its history, ``view_run`` for the run on show), and the re-analysis through the same
service as the API, so an older run is never changed.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError
from sqlalchemy.orm import Session

from app.analysis import presentation
from app.analysis.redraw import run_chart
from app.analysis.service import view_run
from app.auth.deps import ClinicalUser, ClinicianUser
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.core.errors import UnprocessableError
from app.core.schemas import EntityId
from app.jobs.dispatcher import Dispatcher, request_dispatcher
from app.patients.service import get_patient
from app.recordings import service
from app.recordings.schemas import ReanalyseRequest
from app.recordings.upload_form import GEOMETRY_SLOT, read_parameters, typed_values
from app.recordings.views import FormDep, chosen_run
from app.simulations.page import simulation_section
from app.users.models import User
from app.web.charts import figure_json
from app.web.templates import render
from estimator.analysis import AnalysisParams

router = APIRouter(include_in_schema=False)

DispatcherDep = Annotated[Dispatcher, Depends(request_dispatcher)]
CHART_TITLE = "Circumference change during the test, with the split of each hold"
# Fits the A4 text width (182 mm ≈ 688 px); the report's caption names the lines.
REPORT_CHART = {"height": 250, "width": 680, "legend": False}


def analysis_context(
    *,
    session: Session,
    user: User,
    recording_id: int,
    run_id: int | None,
    data_dir,
    chart: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Everything the analysis page and the report show of one run; both views audited."""
    recording, history = service.view_recording(
        session=session, recording_id=recording_id, user=user
    )
    run = view_run(session=session, run_id=chosen_run(history, run_id).id, user=user)
    visit = recording.visit
    drawn = run_chart(recording, run, data_dir, title=CHART_TITLE, **(chart or {}))
    return {
        "recording": recording,
        "visit": visit,
        "patient": get_patient(session=session, patient_id=visit.patient_id, user=user),
        "run": run,
        "is_latest": run.id == history[0].id,
        "status_word": presentation.STATUS_WORDS.get(run.status, run.status),
        "headline": presentation.headline(run.result) if run.result else None,
        "cycles": presentation.cycle_rows(run.result) if run.result else [],
        "warnings": (run.result or {}).get("warnings", []),
        "parameters": presentation.parameter_rows(run),
        "history": presentation.history_rows(history),
        "chart": drawn,
        "figure": figure_json(drawn.figure) if drawn.figure else None,
        "m_range": AnalysisParams().m_range,
        "status_url": f"/recordings/{recording.id}/runs/{run.id}/status",
    }


def analysis_page(
    request: Request,
    *,
    session: Session,
    user: User,
    recording_id: int,
    run_id: int | None,
    data_dir,
    form_values: dict[str, str] | None = None,
    form_errors: dict[str, str] | None = None,
    simulation_id: int | None = None,
    simulation_values: dict[str, str] | None = None,
    simulation_errors: dict[str, str] | None = None,
    status_code: int = 200,
) -> HTMLResponse:
    context = analysis_context(
        session=session, user=user, recording_id=recording_id, run_id=run_id, data_dir=data_dir
    )
    simulations = simulation_section(
        session=session, user=user, run=context["run"], simulation_id=simulation_id
    )
    return render(
        request,
        "analysis/analysis.html",
        user=user,
        status_code=status_code,
        nav="patients",
        values=form_values or presentation.reanalyse_values(context["run"]),
        errors=form_errors or {},
        simulation_values=simulation_values or {},
        simulation_errors=simulation_errors or {},
        **context,
        **simulations,
    )


@router.get("/recordings/{recording_id}", response_class=HTMLResponse)
def recording_analysis(
    request: Request,
    recording_id: EntityId,
    user: ClinicalUser,
    session: SessionDep,
    settings: SettingsDep,
    run: int | None = None,
    simulation: int | None = None,
) -> HTMLResponse:
    return analysis_page(
        request,
        session=session,
        user=user,
        recording_id=recording_id,
        run_id=run,
        data_dir=settings.data_dir,
        simulation_id=simulation,
    )


@router.get("/recordings/{recording_id}/report", response_class=HTMLResponse)
def recording_report(
    request: Request,
    recording_id: EntityId,
    user: ClinicalUser,
    session: SessionDep,
    settings: SettingsDep,
    run: int | None = None,
) -> HTMLResponse:
    context = analysis_context(
        session=session,
        user=user,
        recording_id=recording_id,
        run_id=run,
        data_dir=settings.data_dir,
        chart=REPORT_CHART,
    )
    return render(request, "analysis/report.html", user=user, nav="patients", **context)


@router.post("/recordings/{recording_id}/reanalyse")
def reanalyse(
    request: Request,
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
    form: FormDep,
) -> Response:
    """A new run with the values of the form (the run on show stays as it is)."""
    fields = read_parameters(form)
    values = typed_values(form)
    if not fields.errors:
        try:
            asked = reanalyse_request(values)
            run = service.reanalyse(
                session=session, recording_id=recording_id, request=asked, user=user
            )
        except ValidationError as error:
            fields.errors[GEOMETRY_SLOT] = str(error.errors()[0]["msg"])
        except UnprocessableError as error:
            fields.errors[GEOMETRY_SLOT] = error.message
    if fields.errors:
        shown = form.get("run")
        return analysis_page(
            request,
            session=session,
            user=user,
            recording_id=recording_id,
            run_id=int(shown) if isinstance(shown, str) and shown.isdigit() else None,
            data_dir=settings.data_dir,
            form_values=values,
            form_errors=fields.errors,
            status_code=422,
        )
    dispatcher.dispatch([run.id])
    return RedirectResponse(f"/recordings/{recording_id}/progress?run={run.id}", status_code=303)


def reanalyse_request(values: dict[str, str]) -> ReanalyseRequest:
    """The API's re-analysis request from the form: every field as typed (an emptied
    member of a size pair gives way to the other)."""
    numbers = ("circumference_mm", "re_mm", "r0_mm", "thickness_mm", "b_mm", "chamber_width_mm")
    fields: dict[str, Any] = {
        name: float(values[name].replace(",", ".")) for name in (*numbers, "m") if values[name]
    }
    if values["test"]:
        fields["test"] = values["test"]
    fields["pressures"] = values["pressures"] or None
    return ReanalyseRequest(**fields)
