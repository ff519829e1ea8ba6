"""Requesting, reading and completing simulation runs.

A simulation checks one succeeded analysis run; it only reads that run, and a new
request always makes a new row. The lifecycle (claim, attempt-guarded writes,
requeue) is the one every run table shares (``lifecycle.py``).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, RunStatus
from app.audit.service import record_event
from app.core.errors import ConflictError, NotFoundError, UnprocessableError
from app.jobs.lifecycle import RunLifecycle
from app.recordings.models import Recording
from app.simulations.models import SimulationKind, SimulationRun
from app.simulations.parameters import SimulationParameters
from app.users.models import User
from app.visits.models import Visit
from app.visits.service import get_visit

LIFECYCLE = RunLifecycle(SimulationRun, "simulation")


def _analysis_run_and_visit(session: Session, run_id: int, user: User) -> tuple[AnalysisRun, Visit]:
    """The analysis run and its visit, when the user may see the patient (404 otherwise)."""
    row = session.execute(
        select(AnalysisRun, Recording.visit_id)
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .where(AnalysisRun.id == run_id)
    ).first()
    if row is None:
        raise NotFoundError(f"analysis run {run_id} not found")
    return row.AnalysisRun, get_visit(session=session, visit_id=row.visit_id, user=user)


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
) -> SimulationRun:
    """A new queued simulation of a succeeded analysis run (of ``recording_id``, when given:
    404 otherwise); audited, commits. Without a user, requested by the service itself
    (the automatic simulation after an analysis)."""
    visit: Visit | None = None
    if user is not None:
        run, visit = _analysis_run_and_visit(session, analysis_run_id, user)
    else:
        run = session.get(AnalysisRun, analysis_run_id)
        recording = session.get(Recording, run.recording_id) if run is not None else None
        visit = session.get(Visit, recording.visit_id) if recording is not None else None
    if run is None or (recording_id is not None and run.recording_id != recording_id):
        raise NotFoundError(f"analysis run {analysis_run_id} not found")
    check_simulable(run, parameters.kind)
    row = SimulationRun(
        analysis_run_id=run.id,
        kind=parameters.kind.value,
        status=RunStatus.QUEUED.value,
        attempts=0,
        progress=0.0,
        parameters=parameters.model_dump(mode="json"),
        requested_by_id=user.id if user is not None else None,
    )
    session.add(row)
    session.flush()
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


def run_parameters(row: SimulationRun) -> SimulationParameters:
    return SimulationParameters.model_validate(row.parameters)


def _simulation_and_visit(
    session: Session, simulation_id: int, user: User
) -> tuple[SimulationRun, Visit]:
    row = session.get(SimulationRun, simulation_id)
    if row is None:
        raise NotFoundError(f"simulation run {simulation_id} not found")
    _, visit = _analysis_run_and_visit(session, row.analysis_run_id, user)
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
    run, visit = _analysis_run_and_visit(session, analysis_run_id, user)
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


def headline_columns(result: dict[str, Any]) -> dict[str, Any]:
    """The queryable columns repeated from a simulation's JSON result."""
    check = result["check"]
    columns: dict[str, Any] = {
        "rmse_mm": check.get("rmse_mm"),
        "rmse_pct": check.get("rmse_percent_of_drop"),
    }
    calibration = result.get("calibration")
    if calibration is not None:
        mu_ci = calibration.get("mu_kpa_ci95") or [None, None]
        k_ci = calibration.get("k_m2_ci95") or [None, None]
        columns |= {
            "mu_calibrated_kpa": calibration.get("mu_kpa"),
            "mu_calibrated_ci95_low_kpa": mu_ci[0],
            "mu_calibrated_ci95_high_kpa": mu_ci[1],
            "k_calibrated_m2": calibration.get("k_m2"),
            "k_calibrated_ci95_low_m2": k_ci[0],
            "k_calibrated_ci95_high_m2": k_ci[1],
            "m_calibrated": calibration.get("m"),
            "k_status": calibration.get("k_status"),
        }
    return columns


def record_success(session: Session, run_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the simulator's JSON and its headline numbers (only as the claimed attempt)."""
    return LIFECYCLE.succeed(
        session,
        run_id,
        attempt,
        result=result,
        simulator_version=result.get("simulator_version"),
        **headline_columns(result),
    )


def record_failure(
    session: Session, run_id: int, attempt: int, error: str, *, simulator_version: str
) -> bool:
    return LIFECYCLE.fail(session, run_id, attempt, error, simulator_version=simulator_version)
