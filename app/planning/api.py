"""Planning API: predict compression regimens for a patient's leg, read the plans back.
Clinicians and therapists request plans; every staff role reads them, as visits."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.core.deps import SessionDep
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser, StaffUser
from app.jobs.dispatcher import DispatcherDep
from app.planning import service
from app.planning.job import PLAN_JOB
from app.planning.schemas import PlanCreate, PlanRead

router = APIRouter(tags=["plans"])


@router.post(
    "/patients/{patient_id}/plans", response_model=PlanRead, status_code=status.HTTP_202_ACCEPTED
)
def request_plan(
    patient_id: EntityId,
    body: PlanCreate,
    user: ClinicalUser,
    session: SessionDep,
    dispatcher: DispatcherDep,
) -> PlanRead:
    """Queue the prediction of up to three regimens on the leg's tissue values."""
    row = service.create_plan(
        session=session,
        patient_id=patient_id,
        data=body,
        user=user,
        quota=dispatcher.quota(PLAN_JOB),
    )
    dispatcher.dispatch(PLAN_JOB, [row.id])
    session.refresh(row)
    return PlanRead.model_validate(row)


@router.get("/plans/{plan_id}", response_model=PlanRead)
def read_plan(plan_id: EntityId, user: StaffUser, session: SessionDep) -> PlanRead:
    return PlanRead.model_validate(service.view_plan(session=session, plan_id=plan_id, user=user))


@router.get("/patients/{patient_id}/plans", response_model=list[PlanRead])
def list_plans(patient_id: EntityId, user: StaffUser, session: SessionDep) -> list[PlanRead]:
    rows = service.plans_of_patient(session=session, patient_id=patient_id, user=user)
    return [PlanRead.model_validate(row) for row in rows]
