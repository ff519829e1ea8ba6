"""Simulation API: request a re-simulation or calibration of an analysis run, read it back;
choose the run or calibration reported for a recording."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.analysis.reported_value import reported_history
from app.analysis.schemas import ReportedChoiceRequest, ReportedRead
from app.analysis.service import runs_of_recording
from app.core.deps import SessionDep
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser, ClinicianUser
from app.jobs.dispatcher import DispatcherDep
from app.simulations import service
from app.simulations.job import queue_simulation
from app.simulations.parameters import SimulationParameters
from app.simulations.reporting import choose_reported
from app.simulations.schemas import SimulationRequest, SimulationRunRead, SimulationRunSummary

router = APIRouter(tags=["simulations"])


@router.post(
    "/analysis-runs/{run_id}/simulations",
    response_model=SimulationRunSummary,
    status_code=status.HTTP_202_ACCEPTED,
    responses={409: {"description": "The analysis run has not succeeded"}},
)
def request_simulation(
    run_id: EntityId,
    body: SimulationRequest,
    user: ClinicianUser,
    session: SessionDep,
    dispatcher: DispatcherDep,
) -> SimulationRunSummary:
    """Queue a check against the model or a calibration; the analysis run is not changed."""
    row = queue_simulation(
        session=session,
        dispatcher=dispatcher,
        analysis_run_id=run_id,
        parameters=SimulationParameters(**body.model_dump()),
        user=user,
    )
    return SimulationRunSummary.model_validate(row)


@router.get("/analysis-runs/{run_id}/simulations", response_model=list[SimulationRunSummary])
def list_simulations(
    run_id: EntityId, user: ClinicalUser, session: SessionDep
) -> list[SimulationRunSummary]:
    rows = service.simulations_of_analysis_run(session=session, analysis_run_id=run_id, user=user)
    return [SimulationRunSummary.model_validate(row) for row in rows]


@router.get("/simulation-runs/{simulation_id}", response_model=SimulationRunRead)
def read_simulation(
    simulation_id: EntityId, user: ClinicalUser, session: SessionDep
) -> SimulationRunRead:
    return SimulationRunRead.model_validate(
        service.view_simulation(session=session, simulation_id=simulation_id, user=user)
    )


@router.put(
    "/recordings/{recording_id}/reported",
    response_model=ReportedRead,
    tags=["recordings"],
    responses={422: {"description": "A run of another recording, or one not succeeded"}},
)
def choose_reported_values(
    recording_id: EntityId, body: ReportedChoiceRequest, user: ClinicianUser, session: SessionDep
) -> ReportedRead:
    """Report one of the recording's runs, or a calibration of one (its calibrated μ and k),
    with the reason; the choice is audited and can be changed back."""
    choose_reported(session=session, recording_id=recording_id, request=body, user=user)
    runs = runs_of_recording(session=session, recording_id=recording_id)
    return reported_history(session=session, recording_id=recording_id, runs=runs)[0]
