"""A clinician's choice of the values reported for a recording: one of its succeeded
analysis runs, or a succeeded calibration of one (its calibrated μ and k), with the
reason; audited. Choosing the upload's run again changes the choice back."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, ReportedChoice, ReportedSource
from app.analysis.reported_value import reported_history
from app.analysis.schemas import ReportedChoiceRequest
from app.audit.service import record_event
from app.core.errors import PermissionDeniedError, UnprocessableError
from app.identity.models import User
from app.identity.roles import Role
from app.jobs.models import RunStatus
from app.recordings import service as recordings
from app.simulations.models import SimulationKind, SimulationRun


def _reported_run(session: Session, recording_id: int, run_id: int) -> AnalysisRun:
    run = session.get(AnalysisRun, run_id)
    if run is None or run.recording_id != recording_id:
        raise UnprocessableError(
            f"analysis_run_id: run {run_id} is not a run of recording {recording_id}"
        )
    if run.status != RunStatus.SUCCEEDED.value:
        raise UnprocessableError(
            f"analysis_run_id: run {run_id} is {run.status}; only a succeeded run can be reported"
        )
    return run


def _reported_calibration(session: Session, run: AnalysisRun, simulation_id: int) -> SimulationRun:
    row = session.get(SimulationRun, simulation_id)
    if row is None or row.analysis_run_id != run.id:
        raise UnprocessableError(
            f"simulation_run_id: simulation {simulation_id} is not a simulation of analysis "
            f"run {run.id}"
        )
    if row.kind != SimulationKind.CALIBRATION.value:
        raise UnprocessableError(
            f"simulation_run_id: simulation {simulation_id} is a check, not a calibration: "
            "it has no calibrated values"
        )
    if row.status != RunStatus.SUCCEEDED.value or row.mu_calibrated_kpa is None:
        raise UnprocessableError(
            f"simulation_run_id: calibration {simulation_id} is {row.status} and has no "
            "calibrated values to report"
        )
    return row


def choose_reported(
    *, session: Session, recording_id: int, request: ReportedChoiceRequest, user: User
) -> ReportedChoice:
    """Report the run (or calibration) ``request`` names for the recording; audited,
    commits. Clinicians only; 404 for a recording the user may not see, 422 for a run of
    another recording or one that has not succeeded."""
    if not user.has_role(Role.CLINICIAN):
        raise PermissionDeniedError("only a clinician chooses the values reported")
    recording, visit = recordings.get_recording(
        session=session, recording_id=recording_id, user=user
    )
    run = _reported_run(session, recording.id, request.analysis_run_id)
    values: dict[str, object] = {}
    source = ReportedSource.STANDARD
    if request.simulation_run_id is not None:
        calibration = _reported_calibration(session, run, request.simulation_run_id)
        source = ReportedSource.CALIBRATED
        values = {
            "mu_kpa": calibration.mu_calibrated_kpa,
            "mu_ci95_low_kpa": calibration.mu_calibrated_ci95_low_kpa,
            "mu_ci95_high_kpa": calibration.mu_calibrated_ci95_high_kpa,
            "k_m2": calibration.k_calibrated_m2,
            "k_ci95_low_m2": calibration.k_calibrated_ci95_low_m2,
            "k_ci95_high_m2": calibration.k_calibrated_ci95_high_m2,
            "k_status": calibration.k_status,
        }
    choice = ReportedChoice(
        recording_id=recording.id,
        analysis_run_id=run.id,
        simulation_run_id=request.simulation_run_id,
        source=source.value,
        reason=request.reason,
        chosen_by_id=user.id,
        **values,
    )
    session.add(choice)
    session.flush()
    record_event(
        session,
        actor=user,
        action="update",
        entity_type="reported_value",
        entity_id=recording.id,
        patient_id=visit.patient_id,
        new={
            "analysis_run_id": run.id,
            "simulation_run_id": request.simulation_run_id,
            "source": source.value,
        },
        detail=request.reason,
    )
    session.commit()
    return choice


def newest_calibration(session: Session, run: AnalysisRun) -> SimulationRun | None:
    """The run's newest succeeded calibration with calibrated values: what can be reported."""
    return session.scalars(
        select(SimulationRun)
        .where(
            SimulationRun.analysis_run_id == run.id,
            SimulationRun.kind == SimulationKind.CALIBRATION.value,
            SimulationRun.status == RunStatus.SUCCEEDED.value,
            SimulationRun.mu_calibrated_kpa.is_not(None),
        )
        .order_by(SimulationRun.id.desc())
        .limit(1)
    ).first()


def reported_section(
    *,
    session: Session,
    run: AnalysisRun,
    history: list[AnalysisRun],
    error: str | None = None,
) -> dict[str, Any]:
    """The analysis page's context for the reported values of the recording of ``run`` (the
    run on show), with what of ``run`` can be reported instead; not audited (the page's
    view of the recording is)."""
    reported = reported_history(session=session, recording_id=run.recording_id, runs=history)
    current = reported[0] if reported else None
    succeeded = run.status == RunStatus.SUCCEEDED.value
    return {
        "reported": current,
        "reported_history": reported,
        "reportable_standard": succeeded
        and not (
            current is not None
            and current.analysis_run_id == run.id
            and current.source == ReportedSource.STANDARD
        ),
        "reportable_calibration": newest_calibration(session, run) if succeeded else None,
        "reported_error": error,
    }
