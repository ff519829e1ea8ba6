"""Pages of the patients domain: the list, the patient page with its trends, and the forms.

Clinicians and therapists see identifying fields and measurements; admins see
the pseudonymous record (study code, diagnosis, visits) only, as the API allows.
"""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError

from app.auth.deps import ClinicianUser, StaffUser
from app.core.db import SessionDep
from app.core.errors import ConflictError, UnprocessableError
from app.core.schemas import EntityId, text
from app.patients import service
from app.patients.forms import patient_values
from app.patients.models import AffectedSide, IslStage, Patient, Sex
from app.patients.overview import patient_overview
from app.patients.schemas import PatientCreate, PatientUpdate
from app.patients.service import PATIENT_FIELDS
from app.trends.charts import MU, K, has_measurements, treatment_lines, trend_figure
from app.trends.service import CourseSummary, course_summaries
from app.trends.summary import k_change_of, limb_courses, mu_change_of
from app.users.models import User
from app.visits.schemas import Treatment
from app.web.charts import figure_json
from app.web.forms import FORM_LEVEL, blank_to_none, field_errors, given, posted_form
from app.web.templates import render

router = APIRouter(include_in_schema=False)

PAGE_SIZE = 50
TIMELINE_LIMIT = 500
CHOICES = {
    "sex": [(s.value, s.value) for s in Sex],
    "stage": [("", "— choose —"), *((s.value, f"ISL stage {s.value}") for s in IslStage)],
    "affected_side": [("", "— choose —"), *((s.value, s.value) for s in AffectedSide)],
}

FormData = Annotated[dict[str, str], Depends(posted_form)]


def page_numbers(current: int, last: int, around: int = 2) -> list[int | None]:
    """Page links: first, last and those near the current page; None marks a gap."""
    shown = sorted({1, last, *range(max(1, current - around), min(last, current + around) + 1)})
    links: list[int | None] = []
    for number in shown:
        if links and number - (links[-1] or 0) > 1:
            links.append(None)
        links.append(number)
    return links


def list_row(patient: Patient, summary: CourseSummary | None) -> dict:
    """What one row of the list shows of a patient's course, with the change arrows."""
    row = {"patient": patient, "summary": summary, "mu": None, "k": None}
    if summary is None or summary.latest is None:
        return row
    if summary.baseline.visit_id != summary.latest.visit_id:
        row["mu"] = mu_change_of(summary.baseline, summary.latest)
        row["k"] = k_change_of(summary.baseline, summary.latest)
    return row


@router.get("/patients", response_class=HTMLResponse)
def patient_list(
    request: Request,
    session: SessionDep,
    user: StaffUser,
    q: Annotated[text(100, min_length=0) | None, Query()] = None,
    page: Annotated[int, Query(ge=1, le=100_000)] = 1,
) -> HTMLResponse:
    filters = service.PatientFilter(q=q or None)
    patients, total = service.list_patients(
        session=session, filters=filters, user=user, limit=PAGE_SIZE, offset=(page - 1) * PAGE_SIZE
    )
    summaries = (
        course_summaries(session=session, patients=patients, user=user) if user.is_clinical else {}
    )
    last_page = max(1, math.ceil(total / PAGE_SIZE))
    return render(
        request,
        "patients/list.html",
        user=user,
        nav="patients",
        q=q or "",
        rows=[list_row(patient, summaries.get(patient.id)) for patient in patients],
        total=total,
        page=page,
        last_page=last_page,
        page_links=page_numbers(page, last_page),
        first_shown=(page - 1) * PAGE_SIZE + 1,
    )


def _patient_form(
    request: Request,
    user: User,
    *,
    patient: Patient | None,
    values: dict[str, str],
    errors: dict[str, str] | None = None,
    status_code: int = 200,
) -> HTMLResponse:
    return render(
        request,
        "patients/form.html",
        user=user,
        nav="patients",
        patient=patient,
        values=values,
        errors=errors or {},
        choices=CHOICES,
        status_code=status_code,
    )


@router.get("/patients/new", response_class=HTMLResponse)
def new_patient_form(request: Request, user: ClinicianUser) -> HTMLResponse:
    return _patient_form(request, user, patient=None, values={"sex": "unknown"})


@router.post("/patients/new")
def create_patient(
    request: Request, session: SessionDep, user: ClinicianUser, form: FormData
) -> Response:
    try:
        data = PatientCreate(**given(blank_to_none(form, PATIENT_FIELDS)))
        patient = service.create_patient(session=session, data=data, actor=user)
    except ValidationError as error:
        errors = field_errors(error, PATIENT_FIELDS)
        return _patient_form(
            request, user, patient=None, values=form, errors=errors, status_code=422
        )
    except ConflictError as error:
        session.rollback()
        return _patient_form(
            request,
            user,
            patient=None,
            values=form,
            errors={FORM_LEVEL: error.message},
            status_code=409,
        )
    return RedirectResponse(f"/patients/{patient.id}", status_code=303)


@router.get("/patients/{patient_id}", response_class=HTMLResponse)
def patient_page(
    request: Request, patient_id: EntityId, session: SessionDep, user: StaffUser
) -> HTMLResponse:
    overview = patient_overview(
        session=session, patient_id=patient_id, user=user, visit_limit=TIMELINE_LIMIT
    )
    patient, visits = overview.patient, overview.visits
    context: dict = {"recordings": {}, "trend": overview.trend, "courses": [], "figures": {}}
    for state in overview.recordings:
        context["recordings"].setdefault(state.visit_id, []).append(state)
    trend = overview.trend
    if trend is not None:
        context["courses"] = limb_courses(trend)
        if has_measurements(trend):
            context["figures"] = {
                "mu": figure_json(trend_figure(trend, MU)),
                "k": figure_json(trend_figure(trend, K)),
            }
        context["ratios"] = [v for v in trend.visits if v.affected_to_unaffected is not None]
    return render(
        request,
        "patients/detail.html",
        user=user,
        nav="patients",
        patient=patient,
        visits=list(reversed(visits)),
        treatments={
            v.id: treatment_lines(Treatment.model_validate(v, from_attributes=True), quote=str)
            for v in visits
        },
        visit_total=overview.visit_total,
        timeline_limit=TIMELINE_LIMIT,
        **context,
    )


@router.get("/patients/{patient_id}/edit", response_class=HTMLResponse)
def edit_patient_form(
    request: Request, patient_id: EntityId, session: SessionDep, user: ClinicianUser
) -> HTMLResponse:
    patient = service.view_patient(session=session, patient_id=patient_id, user=user)
    return _patient_form(request, user, patient=patient, values=patient_values(patient))


@router.post("/patients/{patient_id}/edit")
def update_patient(
    request: Request,
    patient_id: EntityId,
    session: SessionDep,
    user: ClinicianUser,
    form: FormData,
) -> Response:
    patient = service.get_patient(session=session, patient_id=patient_id, user=user)
    missing = {
        name: "Required." for name in service.REQUIRED_FIELDS if not form.get(name, "").strip()
    }
    if missing:
        return _patient_form(
            request, user, patient=patient, values=form, errors=missing, status_code=422
        )
    try:
        data = PatientUpdate(**blank_to_none(form, PATIENT_FIELDS))
        service.update_patient(session=session, patient_id=patient.id, data=data, actor=user)
    except ValidationError as error:
        errors = field_errors(error, PATIENT_FIELDS)
        return _patient_form(
            request, user, patient=patient, values=form, errors=errors, status_code=422
        )
    except (ConflictError, UnprocessableError) as error:
        session.rollback()
        return _patient_form(
            request,
            user,
            patient=patient,
            values=form,
            errors={FORM_LEVEL: error.message},
            status_code=error.status_code,
        )
    return RedirectResponse(f"/patients/{patient.id}", status_code=303)
