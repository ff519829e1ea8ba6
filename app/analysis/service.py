"""Creating, claiming and completing analysis runs.

A run moves queued → running → succeeded | failed through the lifecycle every run
table shares (``app/simulations/lifecycle.py``): every transition is one conditional
UPDATE, so two deliveries of the same job cannot both run it, and a worker that lost
its run (swept after a crash) cannot overwrite the result of the attempt that
replaced it: each write names the attempt it belongs to.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, RunStatus
from app.analysis.parameters import AnalysisParameters
from app.audit.service import record_event
from app.core.errors import NotFoundError
from app.jobs.lifecycle import MAX_ATTEMPTS as MAX_ATTEMPTS
from app.jobs.lifecycle import RunLifecycle
from app.recordings.models import Recording
from app.users.models import User
from app.visits.service import get_visit

LIFECYCLE = RunLifecycle(AnalysisRun, "analysis")


def create_run(
    *, session: Session, recording: Recording, parameters: AnalysisParameters, actor: User | None
) -> AnalysisRun:
    """A new queued run of ``recording``; older runs stay as they are."""
    run = AnalysisRun(
        recording_id=recording.id,
        status=RunStatus.QUEUED.value,
        attempts=0,
        progress=0.0,
        parameters=parameters.model_dump(mode="json"),
        requested_by_id=actor.id if actor is not None else None,
    )
    session.add(run)
    session.flush()
    return run


def run_parameters(run: AnalysisRun) -> AnalysisParameters:
    return AnalysisParameters.model_validate(run.parameters)


def view_run(*, session: Session, run_id: int, user: User) -> AnalysisRun:
    """The run, when the user may see the patient it belongs to (404 otherwise); audited."""
    row = session.execute(
        select(AnalysisRun, Recording.visit_id)
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .where(AnalysisRun.id == run_id)
    ).first()
    if row is None:
        raise NotFoundError(f"analysis run {run_id} not found")
    visit = get_visit(session=session, visit_id=row.visit_id, user=user)
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="analysis_run",
        entity_id=run_id,
        patient_id=visit.patient_id,
    )
    session.commit()
    return row.AnalysisRun


def runs_of_recording(*, session: Session, recording_id: int) -> list[AnalysisRun]:
    """Every run of a recording, newest first."""
    query = (
        select(AnalysisRun)
        .where(AnalysisRun.recording_id == recording_id)
        .order_by(AnalysisRun.id.desc())
    )
    return list(session.scalars(query))


def latest_succeeded_runs() -> Select:
    """Per recording, the id of its newest succeeded run (columns recording_id, run_id)."""
    return (
        select(AnalysisRun.recording_id, func.max(AnalysisRun.id).label("run_id"))
        .where(AnalysisRun.status == RunStatus.SUCCEEDED.value)
        .group_by(AnalysisRun.recording_id)
    )


def claim_run(session: Session, run_id: int) -> int | None:
    """Move a queued run to running; return its attempt number, or None if it was not queued."""
    return LIFECYCLE.claim(session, run_id)


def record_progress(session: Session, run_id: int, attempt: int, fraction: float) -> bool:
    return LIFECYCLE.progress(session, run_id, attempt, fraction)


def record_success(session: Session, run_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the estimator's full JSON and its headline numbers."""
    return LIFECYCLE.succeed(
        session,
        run_id,
        attempt,
        result=result,
        estimator_version=result.get("estimator_version"),
        **headline_columns(result),
    )


def record_failure(
    session: Session, run_id: int, attempt: int, error: str, *, estimator_version: str
) -> bool:
    return LIFECYCLE.fail(session, run_id, attempt, error, estimator_version=estimator_version)


def release_run(session: Session, run_id: int, attempt: int) -> bool:
    """Give a claimed run back to the queue (its job hit an infrastructure error)."""
    return LIFECYCLE.release(session, run_id, attempt)


def headline_columns(result: dict[str, Any]) -> dict[str, Any]:
    """The queryable columns repeated from the JSON contract's ``result`` object."""
    headline = result["result"]
    mu_ci = headline.get("mu_kpa_ci95") or [None, None]
    k_ci = headline.get("k_m2_ci95") or [None, None]
    return {
        "mu_kpa": headline.get("mu_kpa"),
        "mu_ci95_low_kpa": mu_ci[0],
        "mu_ci95_high_kpa": mu_ci[1],
        "k_m2": headline.get("k_m2"),
        "k_ci95_low_m2": k_ci[0],
        "k_ci95_high_m2": k_ci[1],
        "k_status": headline.get("k_status"),
    }


def mark_dispatched(session: Session, run_ids: list[int]) -> None:
    LIFECYCLE.mark_dispatched(session, run_ids)


def requeue_stuck_runs(session: Session, *, running_since_before: datetime) -> list[int]:
    """Put back runs whose worker died: running since before the cutoff (failed instead after
    ``MAX_ATTEMPTS``). Commits."""
    return LIFECYCLE.requeue_stuck(session, running_since_before=running_since_before)


def runs_to_dispatch(
    session: Session, *, now: datetime, grace: timedelta, resend_after: timedelta
) -> list[int]:
    """Queued runs that no queue holds: never sent, or sent so long ago that the message
    must have been lost."""
    return LIFECYCLE.to_dispatch(session, now=now, grace=grace, resend_after=resend_after)
