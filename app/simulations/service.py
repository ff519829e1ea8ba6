"""Requesting, reading and completing simulation runs.

A simulation checks one succeeded analysis run; it only reads that run, and a new
request always makes a new row. The lifecycle (claim, attempt-guarded writes,
requeue) is the one every job table shares (``app/jobs/lifecycle.py``).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.analysis.service import get_run
from app.audit.service import record_event
from app.core.errors import ConflictError, NotFoundError, UnprocessableError
from app.identity.models import User
from app.jobs.lifecycle import RunLifecycle
from app.jobs.models import RunStatus
from app.jobs.quota import QueueQuota
from app.recordings.models import Recording
from app.simulations.models import SimulationKind, SimulationRun
from app.simulations.parameters import SimulationParameters
from app.simulations.result import StoredSimulation
from app.visits.models import Visit

LIFECYCLE = RunLifecycle(SimulationRun, "simulation")


def check_simulable(run: AnalysisRun, kind: SimulationKind) -> None:
    """Refuse, with the reason, an analysis run that gives the simulator nothing to work on."""
    if run.status != RunStatus.SUCCEEDED.value:
        raise ConflictError(
            f"analysis run {run.id} is {run.status}: only a succeeded analysis can be "
            "checked against the model"
        )
    if kind == SimulationKind.CHECK and run.k_m2 is None:
        raise UnprocessableError(
            f"the permeability of analysis run {run.id} is not determinable: there is no k to "
            "re-simulate the test with (a calibration of μ is still possible)"
        )


def create_simulation(
    *,
    session: Session,
    analysis_run_id: int,
    parameters: SimulationParameters,
    user: User | None,
    recording_id: int | None = None,
    quota: QueueQuota | None = None,
) -> SimulationRun:
    """A new queued simulation of a succeeded analysis run (of ``recording_id``, when given:
    404 otherwise); audited, commits. Without a user, requested by the service itself
    (the automatic simulation after an analysis). With a ``quota``, 429 when the user
    already has as many jobs on the simulation queue as it allows."""
    visit: Visit | None = None
    run: AnalysisRun | None
    if user is not None:
        run, visit = get_run(session=session, run_id=analysis_run_id, user=user)
    else:
        run = session.get(AnalysisRun, analysis_run_id)
        recording = session.get(Recording, run.recording_id) if run is not None else None
        visit = session.get(Visit, recording.visit_id) if recording is not None else None
    if run is None or (recording_id is not None and run.recording_id != recording_id):
        raise NotFoundError(f"analysis run {analysis_run_id} not found")
    check_simulable(run, parameters.kind)
    if user is not None and quota is not None:
        quota.check(session, user)
    row = LIFECYCLE.queue(
        session,
        requested_by=user,
        analysis_run_id=run.id,
        kind=parameters.kind.value,
        parameters=parameters.model_dump(mode="json"),
    )
    record_event(
        session,
        actor=user,
        action="create",
        entity_type="simulation_run",
        entity_id=row.id,
        patient_id=visit.patient_id if visit is not None else None,
        new=row.parameters,
        detail=f"{parameters.kind.value} of analysis run {run.id}",
    )
    session.commit()
    return row


def _simulation_and_visit(
    session: Session, simulation_id: int, user: User
) -> tuple[SimulationRun, Visit]:
    row = session.get(SimulationRun, simulation_id)
    if row is None:
        raise NotFoundError(f"simulation run {simulation_id} not found")
    _, visit = get_run(session=session, run_id=row.analysis_run_id, user=user)
    return row, visit


def view_simulation(*, session: Session, simulation_id: int, user: User) -> SimulationRun:
    """The simulation, when the user may see its patient (404 otherwise); audited."""
    row, visit = _simulation_and_visit(session, simulation_id, user)
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="simulation_run",
        entity_id=row.id,
        patient_id=visit.patient_id,
    )
    session.commit()
    return row


def simulation_status(*, session: Session, simulation_id: int, user: User) -> SimulationRun:
    """The simulation for its progress bar: state only, so not audited (the pages it leads
    to are)."""
    return _simulation_and_visit(session, simulation_id, user)[0]


def simulations_of_analysis_run(
    *, session: Session, analysis_run_id: int, user: User
) -> list[SimulationRun]:
    """Every simulation of an analysis run, newest first; the view is audited."""
    run, visit = get_run(session=session, run_id=analysis_run_id, user=user)
    rows = list(
        session.scalars(
            select(SimulationRun)
            .where(SimulationRun.analysis_run_id == run.id)
            .order_by(SimulationRun.id.desc())
        )
    )
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="simulation_run",
        entity_id=None,
        patient_id=visit.patient_id,
        detail=f"list of {len(rows)} simulations of analysis run {run.id}",
    )
    session.commit()
    return rows


def latest_succeeded_calibrations() -> Select:
    """Per analysis run, the id of its newest succeeded calibration (columns
    analysis_run_id, simulation_run_id)."""
    return (
        select(
            SimulationRun.analysis_run_id,
            func.max(SimulationRun.id).label("simulation_run_id"),
        )
        .where(
            SimulationRun.status == RunStatus.SUCCEEDED.value,
            SimulationRun.kind == SimulationKind.CALIBRATION.value,
        )
        .group_by(SimulationRun.analysis_run_id)
    )


def headline_columns(stored: StoredSimulation) -> dict[str, Any]:
    """The queryable columns repeated from a simulation's stored result."""
    columns: dict[str, Any] = {
        "rmse_mm": stored.check.rmse_mm,
        "rmse_pct": stored.check.rmse_percent_of_drop,
    }
    calibration = stored.calibration
    if calibration is not None:
        mu_low, mu_high = calibration.mu_kpa_ci95 or (None, None)
        k_low, k_high = calibration.k_m2_ci95 or (None, None)
        columns |= {
            "mu_calibrated_kpa": calibration.mu_kpa,
            "mu_calibrated_ci95_low_kpa": mu_low,
            "mu_calibrated_ci95_high_kpa": mu_high,
            "k_calibrated_m2": calibration.k_m2,
            "k_calibrated_ci95_low_m2": k_low,
            "k_calibrated_ci95_high_m2": k_high,
            "m_calibrated": calibration.m,
            "k_status": calibration.k_status,
        }
    return columns


def record_success(session: Session, run_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the simulator's JSON and its headline numbers (only as the claimed attempt)."""
    stored = StoredSimulation.model_validate(result)
    return LIFECYCLE.succeed(
        session,
        run_id,
        attempt,
        result=result,
        simulator_version=stored.simulator_version,
        **headline_columns(stored),
    )
