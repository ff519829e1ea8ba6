"""The visit page: a visit and its treatment composed with its recordings and the state of
their analysis (for clinicians and therapists; admins see the pseudonymous visit only)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from app.analysis.states import recordings_of_visits
from app.core.deps import SessionDep
from app.core.schemas import EntityId
from app.identity.deps import StaffUser
from app.patients.service import view_patient
from app.visits.schemas import Treatment
from app.visits.service import view_visit, visits_of
from app.visits.treatment import treatment_lines
from app.web.templates import render

router = APIRouter(include_in_schema=False)


@router.get("/visits/{visit_id}", response_class=HTMLResponse)
def visit_page(
    request: Request, visit_id: EntityId, session: SessionDep, user: StaffUser
) -> HTMLResponse:
    visit = view_visit(session=session, visit_id=visit_id, user=user)
    patient = view_patient(session=session, patient_id=visit.patient_id, user=user)
    recordings = (
        recordings_of_visits(
            session=session, patient_id=patient.id, visit_ids=[visit.id], user=user
        )
        if user.is_clinical
        else []
    )
    # The pseudonymous view counts days from the patient's first visit instead of dates.
    (first, *_), _ = visits_of(session=session, patient_id=patient.id, limit=1)
    return render(
        request,
        "visits/detail.html",
        first_visit_at=first.visit_at,
        user=user,
        nav="patients",
        visit=visit,
        patient=patient,
        treatment=treatment_lines(Treatment.model_validate(visit, from_attributes=True), quote=str),
        recordings=recordings,
    )
