"""Analysis API: a run's status, progress and result (for clients that poll), a recording
with every run of it and its reported values, and a re-analysis."""

from __future__ import annotations

from fastapi import APIRouter

from app.analysis import service
from app.analysis.job import reanalyse_and_queue
from app.analysis.reported_value import reported_history
from app.analysis.schemas import (
    AnalysisRunRead,
    AnalysisRunSummary,
    ReanalyseRequest,
    RecordingWithRuns,
)
from app.core.deps import SessionDep
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser, ClinicianUser
from app.jobs.dispatcher import DispatcherDep
from app.recordings.schemas import RecordingRead
from app.web.size_limit import SizeLimitedRoute

router = APIRouter(tags=["analysis"])
# The recordings' routes that show or add runs; their bodies are size-limited like an upload.
recording_router = APIRouter(tags=["recordings"], route_class=SizeLimitedRoute)


@router.get("/analysis-runs/{run_id}", response_model=AnalysisRunRead)
def read_analysis_run(run_id: EntityId, user: ClinicalUser, session: SessionDep) -> AnalysisRunRead:
    return AnalysisRunRead.model_validate(
        service.view_run(session=session, run_id=run_id, user=user)
    )


@recording_router.get("/recordings/{recording_id}", response_model=RecordingWithRuns)
def read_recording(
    recording_id: EntityId, user: ClinicalUser, session: SessionDep
) -> RecordingWithRuns:
    recording, history = service.view_recording(
        session=session, recording_id=recording_id, user=user
    )
    reported = reported_history(session=session, recording_id=recording.id, runs=history)
    return RecordingWithRuns(
        **RecordingRead.model_validate(recording).model_dump(),
        runs=[AnalysisRunSummary.model_validate(run) for run in history],
        reported=reported[0] if reported else None,
    )


@recording_router.post(
    "/recordings/{recording_id}/reanalyse",
    status_code=202,
    response_model=AnalysisRunRead,
    summary="Queue a new analysis of a recording; earlier runs are kept",
)
def reanalyse_recording(
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    dispatcher: DispatcherDep,
    request: ReanalyseRequest | None = None,
) -> AnalysisRunRead:
    run = reanalyse_and_queue(
        session=session,
        dispatcher=dispatcher,
        recording_id=recording_id,
        request=request or ReanalyseRequest(),
        user=user,
    )
    return AnalysisRunRead.model_validate(run)
