"""The "Plan treatment" page of a patient, for clinicians and therapists: up to three
regimens side by side, run on the simulation queue, compared in a chart and a table.
A plan is shown by its id (``?plan=``); the page reloads itself while it runs."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.core.deps import SessionDep
from app.core.errors import UnprocessableError
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser
from app.identity.models import User
from app.jobs.dispatcher import DispatcherDep
from app.jobs.quota import QueueQuotaError
from app.patients.models import Patient
from app.patients.service import view_patient
from app.planning import service
from app.planning.charts import cumulative_figure
from app.planning.form import PlanFormError, initial_values, plan_create
from app.planning.job import PLAN_JOB
from app.planning.models import TreatmentPlan
from app.planning.schemas import MAX_REGIMENS
from app.web.charts import figure_json
from app.web.forms import TextFormDep
from app.web.templates import render

router = APIRouter(include_in_schema=False)


def _page(
    request: Request,
    user: User,
    patient: Patient,
    values: dict[str, str],
    plan: TreatmentPlan | None = None,
    errors: dict[str, str] | None = None,
    status_code: int = 200,
) -> HTMLResponse:
    results = (plan.result or {}).get("regimens", []) if plan is not None else []
    return render(
        request,
        "planning/plan.html",
        user=user,
        nav="patients",
        patient=patient,
        values=values,
        errors=errors or {},
        plan=plan,
        results=results,
        figure=figure_json(cumulative_figure(results)) if results else None,
        slots=range(1, MAX_REGIMENS + 1),
        status_code=status_code,
    )


@router.get("/patients/{patient_id}/plan", response_class=HTMLResponse)
def plan_page(
    request: Request,
    patient_id: EntityId,
    session: SessionDep,
    user: ClinicalUser,
    plan: int | None = None,
) -> HTMLResponse:
    patient = view_patient(session=session, patient_id=patient_id, user=user)
    row = service.view_plan(session=session, plan_id=plan, user=user) if plan else None
    if row is not None and row.patient_id != patient.id:
        row = None
    values = (
        _flat(row.inputs)
        if row is not None
        else initial_values(service.latest_visit(session=session, patient_id=patient.id, user=user))
    )
    return _page(request, user, patient, values, plan=row)


@router.post("/patients/{patient_id}/plan")
def request_plan(
    request: Request,
    patient_id: EntityId,
    session: SessionDep,
    user: ClinicalUser,
    dispatcher: DispatcherDep,
    form: TextFormDep,
) -> Response:
    patient = view_patient(session=session, patient_id=patient_id, user=user)
    try:
        row = service.create_plan(
            session=session,
            patient_id=patient.id,
            data=plan_create(form),
            user=user,
            quota=dispatcher.quota(PLAN_JOB),
        )
    except PlanFormError as invalid:
        return _page(request, user, patient, form, errors=invalid.errors, status_code=422)
    except QueueQuotaError as busy:
        session.rollback()
        return _page(request, user, patient, form, errors={"form": busy.message}, status_code=429)
    except UnprocessableError as refused:
        session.rollback()
        return _page(
            request, user, patient, form, errors={"form": refused.message}, status_code=422
        )
    dispatcher.dispatch(PLAN_JOB, [row.id])
    return RedirectResponse(f"/patients/{patient.id}/plan?plan={row.id}", status_code=303)


def _flat(inputs: dict) -> dict[str, str]:
    """A stored request as the form's values (to edit and run again)."""
    values = {name: str(inputs.get(name, "")) for name in ("leg", "tissue", "model", "mesh")}
    for n, regimen in enumerate(inputs.get("regimens", []), start=1):
        values[f"r{n}_name"] = regimen["name"]
        values[f"r{n}_mode"] = regimen["mode"]
        values[f"r{n}_widths_mm"] = ", ".join(f"{c['width_mm']:g}" for c in regimen["chambers"])
        values[f"r{n}_pressures_mmhg"] = ", ".join(
            f"{c['pressure_mmhg']:g}" for c in regimen["chambers"]
        )
        for name in ("inflation_s", "hold_s", "deflation_s", "pause_s", "session_min"):
            values[f"r{n}_{name}"] = f"{regimen[name]:g}"
    return values
