"""The analysis page of a recording, composed with its simulations, and its printable report.

Both pages go through the audited reads (``view_recording`` for the recording and its
history, ``view_run`` for the run on show). The re-analysis and the simulation requests
go through the same services as the API, so an older run is never changed; a refused
request shows the page again with the reason beside the field it concerns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError
from sqlalchemy.orm import Session

from app.analysis import presentation
from app.analysis.chart import run_chart
from app.analysis.findings import shown_findings
from app.analysis.job import reanalyse_and_queue
from app.analysis.presentation import progress_links
from app.analysis.reported_value import reported_history
from app.analysis.result import StoredAnalysis
from app.analysis.schemas import ReanalyseRequest, ReportedChoiceRequest
from app.analysis.service import (
    chosen_run,
    run_parameters,
    runs_of_recording,
    view_recording,
    view_run,
)
from app.core.deps import SessionDep, SettingsDep
from app.core.errors import DomainError, NotFoundError, UnprocessableError
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser, ClinicianUser
from app.identity.models import User
from app.jobs.dispatcher import DispatcherDep
from app.patients.service import get_patient
from app.recordings.parameter_form import (
    FORM_FIELDSETS,
    GEOMETRY_SLOT,
    form_values,
    read_parameters,
)
from app.simulations import form as simulation_form
from app.simulations.job import queue_simulation
from app.simulations.reporting import choose_reported, reported_section
from app.simulations.section import simulation_section
from app.web.charts import figure_json
from app.web.forms import FormDep
from app.web.templates import render

router = APIRouter(include_in_schema=False)

CHART_TITLE = "Circumference change during the test, with the split of each hold"
# Fits the A4 text width (182 mm ≈ 688 px); the report's caption names the lines.
REPORT_CHART: dict[str, Any] = {"height": 250, "width": 680, "legend": False}


def analysis_context(
    *,
    session: Session,
    user: User,
    recording_id: int,
    run_id: int | None,
    data_dir: Path,
    chart: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Everything the analysis page and the report show of one run; both views audited."""
    recording, history = view_recording(session=session, recording_id=recording_id, user=user)
    run = view_run(session=session, run_id=chosen_run(history, run_id).id, user=user)
    visit = recording.visit
    drawn = run_chart(recording, run, data_dir, title=CHART_TITLE, **(chart or {}))
    stored = StoredAnalysis.read(run.result)
    return {
        "recording": recording,
        "visit": visit,
        "patient": get_patient(session=session, patient_id=visit.patient_id, user=user),
        "run": run,
        "is_latest": run.id == history[0].id,
        "status_word": presentation.STATUS_WORDS.get(run.status, run.status),
        "headline": presentation.AnalysisHeadline.of(stored) if stored else None,
        "cycles": presentation.cycle_rows(stored) if stored else [],
        "warnings": stored.warnings if stored else [],
        "findings": shown_findings(stored) if stored else [],
        "parameters": presentation.parameter_rows(run),
        "history": presentation.history_rows(history),
        "runs": history,
        "chart": drawn,
        "figure": figure_json(drawn.figure) if drawn.figure else None,
        "parameter_fieldsets": FORM_FIELDSETS,
        "status_url": progress_links(recording.id, run.id)["status_url"],
    }


def analysis_page(
    request: Request,
    *,
    session: Session,
    user: User,
    recording_id: int,
    run_id: int | None,
    data_dir: Path,
    form_values_shown: dict[str, str] | None = None,
    form_errors: dict[str, str] | None = None,
    simulation_id: int | None = None,
    simulation_values: dict[str, str] | None = None,
    simulation_errors: dict[str, str] | None = None,
    status_code: int = 200,
    reported_error: str | None = None,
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
        values=form_values_shown or form_values(run_parameters(context["run"])),
        errors=form_errors or {},
        simulation_values=simulation_values or {},
        simulation_errors=simulation_errors or {},
        **context,
        **simulations,
        **reported_section(
            session=session, run=context["run"], history=context["runs"], error=reported_error
        ),
    )


def shown_run(form: FormDep) -> int | None:
    """The run the page showed when its form was sent."""
    shown = form.get("run")
    return int(shown) if isinstance(shown, str) and shown.isdigit() else None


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
    if run is None:  # the report is of the reported run unless another is asked for
        reported = reported_history(
            session=session,
            recording_id=recording_id,
            runs=runs_of_recording(session=session, recording_id=recording_id),
        )
        run = reported[0].analysis_run_id if reported else None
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
    """A new run with the values of the form (the run on show stays as it is); every field
    as typed, an emptied member of a size pair giving way to the other."""
    fields = read_parameters(form)
    if not fields.errors:
        try:
            run = reanalyse_and_queue(
                session=session,
                dispatcher=dispatcher,
                recording_id=recording_id,
                request=ReanalyseRequest(**fields.request_values()),
                user=user,
            )
        except ValidationError as error:
            fields.errors[GEOMETRY_SLOT] = str(error.errors()[0]["msg"])
        except UnprocessableError as error:
            fields.errors[GEOMETRY_SLOT] = error.message
        else:
            return RedirectResponse(
                progress_links(recording_id, run.id)["progress_url"], status_code=303
            )
    return analysis_page(
        request,
        session=session,
        user=user,
        recording_id=recording_id,
        run_id=shown_run(form),
        data_dir=settings.data_dir,
        form_values_shown=fields.values,
        form_errors=fields.errors,
        status_code=422,
    )


@router.post("/recordings/{recording_id}/simulations")
def request_simulation(
    request: Request,
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
    form: FormDep,
) -> Response:
    """A new simulation of the analysis run on show; 303 back to its page."""
    run_id = shown_run(form)
    if run_id is None:
        raise NotFoundError("no analysis run was named")
    errors: dict[str, str] = {}
    try:
        queue_simulation(
            session=session,
            dispatcher=dispatcher,
            analysis_run_id=run_id,
            parameters=simulation_form.form_request(form),
            user=user,
            recording_id=recording_id,
        )
    except ValidationError as error:
        slot, message = simulation_form.problem(error)
        errors[slot] = message
    except NotFoundError:
        raise
    except DomainError as error:
        errors[simulation_form.REQUEST_SLOT] = error.message
    if errors:
        return analysis_page(
            request,
            session=session,
            user=user,
            recording_id=recording_id,
            run_id=run_id,
            data_dir=settings.data_dir,
            simulation_errors=errors,
            simulation_values=simulation_form.typed(form),
            status_code=422,
        )
    return RedirectResponse(f"/recordings/{recording_id}?run={run_id}#simulations", status_code=303)


@router.post("/recordings/{recording_id}/reported")
def choose_reported_values(
    request: Request,
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    form: FormDep,
) -> Response:
    """Report the run or calibration the form names, with its reason; 303 back to the page,
    or the page again with the reason it was refused."""
    run_id = shown_run(form)
    try:
        choice = ReportedChoiceRequest.model_validate(
            {
                "analysis_run_id": form.get("analysis_run_id"),
                "simulation_run_id": form.get("simulation_run_id") or None,
                "reason": form.get("reason") or "",
            }
        )
        choose_reported(session=session, recording_id=recording_id, request=choice, user=user)
    except ValidationError as error:
        problem = error.errors()[0]
        field = ".".join(str(part) for part in problem["loc"])
        message = f"{field}: {problem['msg']}"
    except UnprocessableError as error:
        message = error.message
    else:
        return RedirectResponse(
            f"/recordings/{recording_id}?run={run_id or choice.analysis_run_id}#reported",
            status_code=303,
        )
    return analysis_page(
        request,
        session=session,
        user=user,
        recording_id=recording_id,
        run_id=run_id,
        data_dir=settings.data_dir,
        reported_error=message,
        status_code=422,
    )
