"""Requesting, reading and completing treatment plans.

A plan rests on the tissue values of the patient's reported analysis of that leg (the
run ``app/analysis/reported.py`` selects for the newest analysed recording): "reported"
takes what that recording reports (the clinician's choice: the run's standard μ and k, or
the calibration chosen), "standard" the run's own and "calibrated" its newest succeeded
calibration. A new request always makes a new row; every view is audited.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, ReportedChoice, ReportedSource
from app.analysis.reported import reported_run_id
from app.audit.service import record_event
from app.core.errors import NotFoundError, UnprocessableError
from app.identity.models import User
from app.jobs.lifecycle import RunLifecycle
from app.jobs.quota import QueueQuota
from app.patients.service import get_patient
from app.planning.models import TreatmentPlan
from app.planning.schemas import PlanCreate
from app.recordings.models import Recording
from app.recordings.parameters import AnalysisParameters
from app.simulations.models import SimulationRun
from app.simulations.reporting import newest_calibration
from app.visits.models import Visit
from simulator.version import __version__

LIFECYCLE = RunLifecycle(TreatmentPlan, "plan")


def reported_analysis(session: Session, patient_id: int, leg: str) -> AnalysisRun:
    """The reported run of the patient's newest analysed recording of ``leg``."""
    run = session.scalars(
        select(AnalysisRun)
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .join(Visit, Visit.id == Recording.visit_id)
        .where(
            Visit.patient_id == patient_id,
            Recording.limb == leg,
            AnalysisRun.id == reported_run_id(AnalysisRun.recording_id),
        )
        .order_by(Visit.visit_at.desc(), AnalysisRun.id.desc())
        .limit(1)
    ).first()
    if run is None:
        raise UnprocessableError(
            f"leg: the patient has no analysed recording of the {leg} leg to plan with"
        )
    return run


def _reported_calibration(session: Session, run: AnalysisRun) -> SimulationRun | None:
    """The calibration whose values the run's recording reports, if the clinician chose one
    of this run's; None where the recording reports standard values."""
    choice = session.scalars(
        select(ReportedChoice)
        .where(ReportedChoice.recording_id == run.recording_id)
        .order_by(ReportedChoice.id.desc())
        .limit(1)
    ).first()
    if (
        choice is None
        or choice.source != ReportedSource.CALIBRATED.value
        or choice.analysis_run_id != run.id
        or choice.simulation_run_id is None
    ):
        return None
    return session.get(SimulationRun, choice.simulation_run_id)


def tissue_values(session: Session, run: AnalysisRun, choice: str) -> dict[str, Any]:
    """μ, k and k's interval from the run ("standard"), its newest calibration
    ("calibrated") or what its recording reports ("reported": the calibration a clinician
    chose, else the run's own). The geometry is the run's own."""
    calibration = {
        "standard": lambda: None,
        "calibrated": lambda: newest_calibration(session, run),
        "reported": lambda: _reported_calibration(session, run),
    }[choice]()
    if choice == "calibrated" and calibration is None:
        raise UnprocessableError(
            f"tissue: analysis run {run.id} has no succeeded calibration; plan with the "
            "standard values or calibrate first"
        )
    if calibration is not None:
        mu, k = calibration.mu_calibrated_kpa, calibration.k_calibrated_m2
        low, high = calibration.k_calibrated_ci95_low_m2, calibration.k_calibrated_ci95_high_m2
        source = "calibrated"
    else:
        mu, k, low, high = run.mu_kpa, run.k_m2, run.k_ci95_low_m2, run.k_ci95_high_m2
        source = "standard"
    if mu is None or k is None:
        raise UnprocessableError(
            f"tissue: the permeability of analysis run {run.id} is not determinable, so no "
            "fluid volume can be predicted from it"
        )
    geometry = AnalysisParameters.model_validate(run.parameters).geometry()
    return {
        "mu_kpa": mu,
        "k_m2": k,
        "k_range_m2": [low if low is not None else k, high if high is not None else k],
        "source": source,
        "analysis_run_id": run.id,
        "geometry": {
            "outer_radius_m": geometry.outer_radius_m,
            "core_radius_m": geometry.core_radius_m,
            "drainage_length_m": geometry.drainage_length_m,
        },
    }


def create_plan(
    *,
    session: Session,
    patient_id: int,
    data: PlanCreate,
    user: User,
    quota: QueueQuota | None = None,
) -> TreatmentPlan:
    """A new queued plan for the patient's leg (404 for a patient the user may not see,
    422 without tissue values to plan with, 429 when the user already has as many jobs on
    the simulation queue as ``quota`` allows); audited, commits."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    run = reported_analysis(session, patient.id, data.leg)
    tissue = tissue_values(session, run, data.tissue)
    if quota is not None:
        quota.check(session, user)
    row = LIFECYCLE.queue(
        session,
        requested_by=user,
        patient_id=patient.id,
        leg=data.leg,
        inputs=data.model_dump(mode="json"),
        tissue=tissue,
        model_version=__version__,
    )
    record_event(
        session,
        actor=user,
        action="create",
        entity_type="treatment_plan",
        entity_id=row.id,
        patient_id=patient.id,
        new=row.inputs,
        detail=f"plan of {len(data.regimens)} regimens for the {data.leg} leg",
    )
    session.commit()
    return row


def _plan(session: Session, plan_id: int, user: User) -> TreatmentPlan:
    row = session.get(TreatmentPlan, plan_id)
    if row is None:
        raise NotFoundError(f"plan {plan_id} not found")
    get_patient(session=session, patient_id=row.patient_id, user=user)
    return row


def view_plan(*, session: Session, plan_id: int, user: User) -> TreatmentPlan:
    """The plan, when the user may see its patient (404 otherwise); audited."""
    row = _plan(session, plan_id, user)
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="treatment_plan",
        entity_id=row.id,
        patient_id=row.patient_id,
    )
    session.commit()
    return row


def plans_of_patient(*, session: Session, patient_id: int, user: User) -> list[TreatmentPlan]:
    """Every plan of the patient, newest first; the view is audited."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    rows = list(
        session.scalars(
            select(TreatmentPlan)
            .where(TreatmentPlan.patient_id == patient.id)
            .order_by(TreatmentPlan.id.desc())
        )
    )
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="treatment_plan",
        entity_id=None,
        patient_id=patient.id,
        detail=f"list of {len(rows)} plans",
    )
    session.commit()
    return rows


def record_success(session: Session, plan_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the predictions (only as the claimed attempt)."""
    return LIFECYCLE.succeed(session, plan_id, attempt, result=result)


def latest_visit(*, session: Session, patient_id: int, user: User) -> Visit | None:
    """The patient's latest visit (its recorded regimen starts a new plan), or None."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    return session.scalars(
        select(Visit)
        .where(Visit.patient_id == patient.id)
        .order_by(Visit.visit_at.desc(), Visit.id.desc())
        .limit(1)
    ).first()
