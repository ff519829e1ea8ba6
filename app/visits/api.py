"""Visits: clinicians and therapists record them and their treatment; every role reads
(admins delete them through ``app/removal``)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from app.core.deps import SessionDep, SettingsDep
from app.core.schemas import EntityId, Page, Timestamp
from app.identity.deps import ClinicalUser, StaffUser
from app.identity.models import User
from app.patients.date_shift import shifted, unshifted
from app.visits import service
from app.visits.models import Visit
from app.visits.schemas import VisitClinicalRead, VisitCreate, VisitRead, VisitUpdate

router = APIRouter(tags=["visits"])

VisitOut = VisitClinicalRead | VisitRead


def visit_out(visit: Visit, user: User, secret_key: str) -> VisitOut:
    """The clinical view, or for other roles the pseudonymous one: no notes, and every
    moment moved back by the patient's secret shift, so that no exact date shows."""
    if user.is_clinical:
        return VisitClinicalRead.model_validate(visit)
    read = VisitRead.model_validate(visit)
    moments = ("visit_at", "created_at", "updated_at")
    return read.model_copy(
        update={
            name: shifted(getattr(read, name), visit.patient_id, secret_key) for name in moments
        }
    )


@router.post("/patients/{patient_id}/visits", response_model=VisitOut, status_code=201)
def create_visit(
    patient_id: EntityId,
    data: VisitCreate,
    session: SessionDep,
    settings: SettingsDep,
    user: ClinicalUser,
) -> VisitOut:
    visit = service.create_visit(session=session, patient_id=patient_id, data=data, actor=user)
    return visit_out(visit, user, settings.secret_key.get_secret_value())


@router.get("/patients/{patient_id}/visits", response_model=Page[VisitOut])
def list_visits(
    patient_id: EntityId,
    session: SessionDep,
    settings: SettingsDep,
    user: StaffUser,
    since: Annotated[Timestamp | None, Query(description="Visits at or after")] = None,
    until: Annotated[Timestamp | None, Query(description="Visits before")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> Page[VisitOut]:
    secret_key = settings.secret_key.get_secret_value()
    if not user.is_clinical:
        # The bounds are in the shifted dates this role sees: undo the shift to filter.
        since, until = (
            None if bound is None else unshifted(bound, patient_id, secret_key)
            for bound in (since, until)
        )
    visits, total = service.list_visits(
        session=session,
        patient_id=patient_id,
        user=user,
        since=since,
        until=until,
        limit=limit,
        offset=offset,
    )
    items = [visit_out(visit, user, secret_key) for visit in visits]
    return Page[VisitOut](items=items, total=total, limit=limit, offset=offset)


@router.get("/visits/{visit_id}", response_model=VisitOut)
def get_visit(
    visit_id: EntityId, session: SessionDep, settings: SettingsDep, user: StaffUser
) -> VisitOut:
    visit = service.view_visit(session=session, visit_id=visit_id, user=user)
    return visit_out(visit, user, settings.secret_key.get_secret_value())


@router.patch("/visits/{visit_id}", response_model=VisitOut)
def update_visit(
    visit_id: EntityId,
    data: VisitUpdate,
    session: SessionDep,
    settings: SettingsDep,
    user: ClinicalUser,
) -> VisitOut:
    visit = service.update_visit(session=session, visit_id=visit_id, data=data, actor=user)
    return visit_out(visit, user, settings.secret_key.get_secret_value())
