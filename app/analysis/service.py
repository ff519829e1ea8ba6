"""Creating, claiming and completing analysis runs.

A run moves queued → running → succeeded | failed. Every transition is one
conditional UPDATE, so two deliveries of the same job cannot both run it, and
a worker that lost its run (swept after a crash) cannot overwrite the result
of the attempt that replaced it: each write names the attempt it belongs to.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import Select, func, or_, select, update
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, RunStatus
from app.analysis.parameters import AnalysisParameters
from app.audit.service import record_event
from app.core.db import utcnow
from app.core.errors import NotFoundError
from app.recordings.models import Recording
from app.users.models import User
from app.visits.service import get_visit

ERROR_TEXT_MAX = 2000
# Interrupted attempts (a worker killed mid-job) before a run is given up.
MAX_ATTEMPTS = 3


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
    attempt = session.execute(
        update(AnalysisRun)
        .where(AnalysisRun.id == run_id, AnalysisRun.status == RunStatus.QUEUED.value)
        .values(
            status=RunStatus.RUNNING.value,
            attempts=AnalysisRun.attempts + 1,
            progress=0.0,
            error=None,
            started_at=utcnow(),
        )
        .returning(AnalysisRun.attempts)
    ).scalar_one_or_none()
    session.commit()
    return attempt


def _update_own_attempt(session: Session, run_id: int, attempt: int, **values: Any) -> bool:
    """Apply ``values`` only while the run is still running as ``attempt``; commit."""
    result = session.execute(
        update(AnalysisRun)
        .where(
            AnalysisRun.id == run_id,
            AnalysisRun.status == RunStatus.RUNNING.value,
            AnalysisRun.attempts == attempt,
        )
        .values(**values)
    )
    session.commit()
    return result.rowcount == 1


def record_progress(session: Session, run_id: int, attempt: int, fraction: float) -> bool:
    return _update_own_attempt(session, run_id, attempt, progress=min(max(fraction, 0.0), 1.0))


def record_success(session: Session, run_id: int, attempt: int, result: dict[str, Any]) -> bool:
    """Store the estimator's full JSON and its headline numbers."""
    return _update_own_attempt(
        session,
        run_id,
        attempt,
        status=RunStatus.SUCCEEDED.value,
        progress=1.0,
        result=result,
        estimator_version=result.get("estimator_version"),
        finished_at=utcnow(),
        **headline_columns(result),
    )


def record_failure(
    session: Session, run_id: int, attempt: int, error: str, *, estimator_version: str
) -> bool:
    return _update_own_attempt(
        session,
        run_id,
        attempt,
        status=RunStatus.FAILED.value,
        error=error[:ERROR_TEXT_MAX],
        estimator_version=estimator_version,
        finished_at=utcnow(),
    )


def release_run(session: Session, run_id: int, attempt: int) -> bool:
    """Give a claimed run back to the queue (its job hit an infrastructure error)."""
    return _update_own_attempt(
        session, run_id, attempt, status=RunStatus.QUEUED.value, dispatched_at=None
    )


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
    if run_ids:
        session.execute(
            update(AnalysisRun)
            .where(AnalysisRun.id.in_(run_ids), AnalysisRun.status == RunStatus.QUEUED.value)
            .values(dispatched_at=utcnow())
        )
        session.commit()


def requeue_stuck_runs(session: Session, *, running_since_before: datetime) -> list[int]:
    """Put back runs whose worker died: running since before the cutoff. Commits.

    A run that has already used ``MAX_ATTEMPTS`` is failed instead, so that a
    recording that kills its worker every time cannot occupy the queue forever.
    """
    stuck = (
        AnalysisRun.status == RunStatus.RUNNING.value,
        AnalysisRun.started_at < running_since_before,
    )
    session.execute(
        update(AnalysisRun)
        .where(*stuck, AnalysisRun.attempts >= MAX_ATTEMPTS)
        .values(
            status=RunStatus.FAILED.value,
            error=f"the analysis was interrupted {MAX_ATTEMPTS} times; giving up",
            finished_at=utcnow(),
        )
    )
    run_ids = list(
        session.scalars(
            update(AnalysisRun)
            .where(*stuck)
            .values(status=RunStatus.QUEUED.value, dispatched_at=None)
            .returning(AnalysisRun.id)
        )
    )
    session.commit()
    return run_ids


def runs_to_dispatch(
    session: Session, *, now: datetime, grace: timedelta, resend_after: timedelta
) -> list[int]:
    """Queued runs that no queue holds: never sent (enqueue failed after commit), or sent so
    long ago that the message must have been lost."""
    query = select(AnalysisRun.id).where(
        AnalysisRun.status == RunStatus.QUEUED.value,
        or_(
            (AnalysisRun.dispatched_at.is_(None)) & (AnalysisRun.created_at < now - grace),
            AnalysisRun.dispatched_at < now - resend_after,
        ),
    )
    return list(session.scalars(query.order_by(AnalysisRun.id)))
