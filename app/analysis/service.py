"""Creating, reading and completing analysis runs, and asking for another one.

A run moves queued → running → succeeded | failed through the lifecycle every job table
shares (``app/jobs/lifecycle.py``): every transition is one conditional UPDATE, so two
deliveries of the same job cannot both run it, and a worker that lost its run (swept
after a crash) cannot overwrite the result of the attempt that replaced it: each write
names the attempt it belongs to. A run is never changed once finished: a re-analysis is
a new run.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.headline import headline_columns
from app.analysis.models import AnalysisRun
from app.analysis.result import StoredAnalysis
from app.audit.service import record_event
from app.core.errors import NotFoundError
from app.identity.deps import ensure_role_holder
from app.identity.models import User
from app.jobs.lifecycle import RunLifecycle
from app.recordings import service as recordings
from app.recordings.models import Recording
from app.recordings.parameters import AnalysisParameters, typed_changes
from app.visits.models import Visit

LIFECYCLE = RunLifecycle(AnalysisRun, "analysis")


def create_run(
    *, session: Session, recording: Recording, parameters: AnalysisParameters, actor: User | None
) -> AnalysisRun:
    """A new queued run of ``recording`` (not committed); older runs stay as they are."""
    return LIFECYCLE.queue(
        session,
        requested_by=actor,
        recording_id=recording.id,
        parameters=parameters.model_dump(mode="json"),
    )


def run_parameters(run: AnalysisRun) -> AnalysisParameters:
    return AnalysisParameters.model_validate(run.parameters)


def get_run(*, session: Session, run_id: int, user: User) -> tuple[AnalysisRun, Visit]:
    """The run and its visit, when the user may see the patient it belongs to (404
    otherwise); not audited."""
    # The visit in the same query: a run's status is polled every second while it runs.
    row = session.execute(
        select(AnalysisRun, Visit)
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .join(Visit, Visit.id == Recording.visit_id)
        .where(AnalysisRun.id == run_id)
    ).first()
    if row is None:
        raise NotFoundError(f"analysis run {run_id} not found")
    ensure_role_holder(user)
    return row.AnalysisRun, row.Visit


def view_run(*, session: Session, run_id: int, user: User) -> AnalysisRun:
    """The run, when the user may see the patient it belongs to (404 otherwise); audited."""
    run, visit = get_run(session=session, run_id=run_id, user=user)
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="analysis_run",
        entity_id=run_id,
        patient_id=visit.patient_id,
    )
    session.commit()
    return run


def runs_of_recording(*, session: Session, recording_id: int) -> list[AnalysisRun]:
    """Every run of a recording, newest first."""
    query = (
        select(AnalysisRun)
        .where(AnalysisRun.recording_id == recording_id)
        .order_by(AnalysisRun.id.desc())
    )
    return list(session.scalars(query))


def chosen_run(history: list[AnalysisRun], run_id: int | None) -> AnalysisRun:
    """The run asked for, else the newest (of any state: a page shows what was last asked
    for, with its progress or its failure); 404 when it is not of this recording."""
    if not history:
        raise NotFoundError("this recording has no analysis run")
    if run_id is None:
        return history[0]
    for run in history:
        if run.id == run_id:
            return run
    raise NotFoundError(f"analysis run {run_id} is not a run of this recording")


def view_recording(
    *, session: Session, recording_id: int, user: User
) -> tuple[Recording, list[AnalysisRun]]:
    """The recording with its runs, newest first; the view is audited."""
    recording, _ = recordings.get_recording(session=session, recording_id=recording_id, user=user)
    history = runs_of_recording(session=session, recording_id=recording.id)
    recordings.TRAIL.viewed(session, user, recording)
    session.commit()
    return recording, history


def record_success(session: Session, run_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the estimator's full JSON and its headline numbers (only as the claimed attempt)."""
    stored = StoredAnalysis.model_validate(result)
    return LIFECYCLE.succeed(
        session,
        run_id,
        attempt,
        result=result,
        estimator_version=stored.estimator_version,
        **headline_columns(stored.result),
    )


def uploaded_parameters(session: Session, recording: Recording) -> AnalysisParameters:
    """The parameters of the recording's first run: what was entered at upload."""
    first = session.scalars(
        select(AnalysisRun)
        .where(AnalysisRun.recording_id == recording.id)
        .order_by(AnalysisRun.id)
        .limit(1)
    ).one()
    return run_parameters(first)


def reanalyse(
    *, session: Session, recording_id: int, request: BaseModel, user: User
) -> AnalysisRun:
    """A new queued run with the inputs entered at upload, changed where ``request`` (a
    ``ReanalyseRequest``) gives a value; commits. 422 with the reason for values the
    estimator or the schema refuses."""
    recording, visit = recordings.get_recording(
        session=session, recording_id=recording_id, user=user
    )
    changes = request.model_dump()
    parameters = recordings.checked(
        lambda: uploaded_parameters(session, recording).with_changes(typed_changes(changes))
    )
    recordings.checked(parameters.check)
    run = create_run(session=session, recording=recording, parameters=parameters, actor=user)
    record_event(
        session,
        actor=user,
        action="create",
        entity_type="analysis_run",
        entity_id=run.id,
        patient_id=visit.patient_id,
        new=run.parameters,
        detail=f"re-analysis of recording {recording.id}",
    )
    session.commit()
    return run
