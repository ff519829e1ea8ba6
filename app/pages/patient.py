"""The patient list and the patient page: patients composed with their visits, recordings
and trends.

The patient page shows the patient, the visit timeline, each visit's recordings and the
trend. Each has an API of its own that audits and commits by itself; here the same
reads share one transaction (and the trend reuses the timeline's visits), and the four
audit rows the separate reads would write land together. The list shows each patient's
last visit and the change of the affected limb since its baseline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse
from sqlalchemy.orm import Session

from app.analysis.states import RecordingState, audit_recording_list, recording_states
from app.core.deps import SessionDep
from app.core.schemas import EntityId, Text
from app.identity.deps import StaffUser
from app.identity.models import User
from app.patients import service
from app.patients.models import Patient
from app.patients.service import TRAIL, get_patient
from app.trends.charts import MU, K, has_measurements, ratio_figure, trend_figure
from app.trends.schemas import TrendRead
from app.trends.service import CourseSummary, audit_trend_view, course_summaries, trend_of
from app.trends.summary import k_change_of, limb_courses, mu_change_of
from app.visits.models import Visit
from app.visits.schemas import Treatment
from app.visits.service import audit_visit_list, visits_of
from app.visits.treatment import treatment_lines
from app.web.charts import figure_json
from app.web.templates import render

router = APIRouter(include_in_schema=False)

PAGE_SIZE = 50
TIMELINE_LIMIT = 500


@dataclass(frozen=True)
class PatientOverview:
    patient: Patient
    visits: list[Visit]  # the first ``visit_limit`` of them, in time order
    visit_total: int
    recordings: list[RecordingState]  # clinical roles only
    trend: TrendRead | None  # clinical roles only


def patient_overview(
    *, session: Session, patient_id: int, user: User, visit_limit: int
) -> PatientOverview:
    """The patient page's records; every part of it audited as its own API audits it.

    The audit rows are added after the reads: the first flush of an audit row takes the
    chain's lock (app/audit/chain.py) until the commit, and a query after it would hold
    every other audited request of the service waiting while it runs.
    """
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    everything, total = visits_of(session=session, patient_id=patient.id)
    visits = everything[:visit_limit]
    visit_ids = [visit.id for visit in visits]
    recordings: list[RecordingState] = []
    trend = None
    if user.is_clinical:
        recordings = recording_states(
            session=session, patient_id=patient.id, visit_ids=visit_ids, user=user
        )
        trend = trend_of(session=session, patient=patient, visits=everything)
    TRAIL.viewed(session, user, patient)
    audit_visit_list(session=session, user=user, patient_id=patient.id, shown=len(visits))
    if user.is_clinical:
        audit_recording_list(
            session=session,
            user=user,
            patient_id=patient.id,
            shown=len(recordings),
            visits=len(visit_ids),
        )
        audit_trend_view(session=session, user=user, patient_id=patient.id)
    session.commit()
    return PatientOverview(
        patient=patient, visits=visits, visit_total=total, recordings=recordings, trend=trend
    )


def page_numbers(current: int, last: int, around: int = 2) -> list[int | None]:
    """Page links: first, last and those near the current page; None marks a gap."""
    shown = sorted({1, last, *range(max(1, current - around), min(last, current + around) + 1)})
    links: list[int | None] = []
    for number in shown:
        if links and number - (links[-1] or 0) > 1:
            links.append(None)
        links.append(number)
    return links


def list_row(patient: Patient, summary: CourseSummary | None) -> dict[str, Any]:
    """What one row of the list shows of a patient's course, with the change arrows."""
    row: dict[str, Any] = {"patient": patient, "summary": summary, "mu": None, "k": None}
    if summary is None or summary.baseline is None or summary.latest is None:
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
    q: Annotated[Annotated[str, Text(100, min_length=0)] | None, Query()] = None,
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


@router.get("/patients/{patient_id}", response_class=HTMLResponse)
def patient_page(
    request: Request, patient_id: EntityId, session: SessionDep, user: StaffUser
) -> HTMLResponse:
    overview = patient_overview(
        session=session, patient_id=patient_id, user=user, visit_limit=TIMELINE_LIMIT
    )
    patient, visits = overview.patient, overview.visits
    context: dict[str, Any] = {
        "recordings": {},
        "trend": overview.trend,
        "courses": [],
        "figures": {},
    }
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
        ratios = ratio_figure(trend)
        if ratios is not None:
            context["figures"]["ratio"] = figure_json(ratios)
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
        first_visit_at=visits[0].visit_at if visits else None,
        timeline_limit=TIMELINE_LIMIT,
        **context,
    )
