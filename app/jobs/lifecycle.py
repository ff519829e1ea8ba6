"""The queued → running → succeeded | failed lifecycle of a job's row, for any job table.

Every transition is one conditional UPDATE, so two deliveries of the same job cannot
both run it, and a worker that lost its row (swept after a crash) cannot overwrite
what the attempt that replaced it wrote: each write names the attempt it belongs to.
A running attempt holds a lease on its row (``lease_expires_at``), which its heartbeat
renews; a row whose lease has run out has lost its worker and may be requeued.
The table is built from ``JobRowColumns`` (models.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any, Generic, TypeVar, cast

from sqlalchemy import CursorResult, func, or_, select, true, update
from sqlalchemy.orm import Session

from app.audit.service import Actor
from app.core.db import utcnow
from app.jobs.models import JobRowColumns, RunStatus

ERROR_TEXT_MAX = 2000
# Interrupted attempts (a worker killed mid-job) before a row is given up.
MAX_ATTEMPTS = 3
# The lease of a claim whose caller names none (the default of the job_lease_s setting).
DEFAULT_LEASE = timedelta(seconds=30)

RowT = TypeVar("RowT", bound=JobRowColumns)


@dataclass(frozen=True)
class RunLifecycle(Generic[RowT]):
    """The lifecycle writes of ``model``'s rows; ``noun`` names a row in messages."""

    model: type[RowT]
    noun: str

    def queue(self, session: Session, *, requested_by: Actor | None, **values: Any) -> RowT:
        """A new queued row with ``values`` (added and flushed, not committed: the caller
        commits it with what belongs to it, then dispatches it)."""
        row = self.model(**values)
        row.status = RunStatus.QUEUED.value
        row.attempts = 0
        row.progress = 0.0
        row.requested_by_id = requested_by.id if requested_by is not None else None
        session.add(row)
        session.flush()
        return row

    def unfinished_of(self, session: Session, user_id: int) -> int:
        """How many of ``user_id``'s rows are queued or running."""
        m = self.model
        count = session.scalar(
            select(func.count())
            .select_from(m)
            .where(
                m.requested_by_id == user_id,
                m.status.in_((RunStatus.QUEUED.value, RunStatus.RUNNING.value)),
            )
        )
        return int(count or 0)

    def claim(
        self, session: Session, run_id: int, *, lease: timedelta = DEFAULT_LEASE
    ) -> int | None:
        """Move a queued row to running, leased for ``lease``; its attempt number, or None if
        it was not queued."""
        m = self.model
        now = utcnow()
        attempt = session.execute(
            update(m)
            .where(m.id == run_id, m.status == RunStatus.QUEUED.value)
            .values(
                status=RunStatus.RUNNING.value,
                attempts=m.attempts + 1,
                progress=0.0,
                error=None,
                started_at=now,
                lease_expires_at=now + lease,
            )
            .returning(m.attempts)
        ).scalar_one_or_none()
        session.commit()
        return attempt

    def update_own_attempt(
        self, session: Session, run_id: int, attempt: int, **values: Any
    ) -> bool:
        """Apply ``values`` only while the row is still running as ``attempt``; commit."""
        m = self.model
        # An UPDATE without RETURNING answers with a cursor result, which counts its rows.
        result = cast(
            CursorResult[Any],
            session.execute(
                update(m)
                .where(m.id == run_id, m.status == RunStatus.RUNNING.value, m.attempts == attempt)
                .values(**values)
            ),
        )
        session.commit()
        return result.rowcount == 1

    def renew_lease(self, session: Session, run_id: int, attempt: int, lease: timedelta) -> bool:
        """Extend the lease of ``attempt``; False once the row is no longer its own."""
        return self.update_own_attempt(session, run_id, attempt, lease_expires_at=utcnow() + lease)

    def progress(self, session: Session, run_id: int, attempt: int, fraction: float) -> bool:
        fraction = min(max(fraction, 0.0), 1.0)
        return self.update_own_attempt(session, run_id, attempt, progress=fraction)

    def succeed(self, session: Session, run_id: int, attempt: int, **values: Any) -> bool:
        return self.update_own_attempt(
            session,
            run_id,
            attempt,
            status=RunStatus.SUCCEEDED.value,
            progress=1.0,
            finished_at=utcnow(),
            lease_expires_at=None,
            **values,
        )

    def fail(self, session: Session, run_id: int, attempt: int, error: str, **values: Any) -> bool:
        return self.update_own_attempt(
            session,
            run_id,
            attempt,
            status=RunStatus.FAILED.value,
            error=error[:ERROR_TEXT_MAX],
            finished_at=utcnow(),
            lease_expires_at=None,
            **values,
        )

    def release(self, session: Session, run_id: int, attempt: int) -> bool:
        """Give a claimed row back to the queue (its job hit an infrastructure error)."""
        return self.update_own_attempt(
            session,
            run_id,
            attempt,
            status=RunStatus.QUEUED.value,
            dispatched_at=None,
            lease_expires_at=None,
        )

    def mark_dispatched(self, session: Session, run_ids: list[int]) -> None:
        if run_ids:
            m = self.model
            session.execute(
                update(m)
                .where(m.id.in_(run_ids), m.status == RunStatus.QUEUED.value)
                .values(dispatched_at=utcnow())
            )
            session.commit()

    def requeue_stuck(
        self,
        session: Session,
        *,
        running_since_before: datetime,
        now: datetime | None = None,
        every_running: bool = False,
    ) -> list[int]:
        """Put back rows whose worker died; their ids. Commits.

        A running row is lost when its lease expired before ``now`` (its heartbeat stopped),
        however long its job may run; a row without a lease (claimed before leases existed)
        when it started before ``running_since_before``; with ``every_running``, every
        running row (only this process runs jobs, and it has just started). A row that has
        already used ``MAX_ATTEMPTS`` is failed instead, so that a job that kills its
        worker every time cannot occupy the queue forever.
        """
        m = self.model
        now = now or utcnow()
        lost = or_(
            m.lease_expires_at < now,
            m.lease_expires_at.is_(None) & (m.started_at < running_since_before),
        )
        stuck = (m.status == RunStatus.RUNNING.value, true() if every_running else lost)
        session.execute(
            update(m)
            .where(*stuck, m.attempts >= MAX_ATTEMPTS)
            .values(
                status=RunStatus.FAILED.value,
                error=f"the {self.noun} was interrupted {MAX_ATTEMPTS} times; giving up",
                finished_at=utcnow(),
                lease_expires_at=None,
            )
        )
        run_ids = list(
            session.scalars(
                update(m)
                .where(*stuck)
                .values(status=RunStatus.QUEUED.value, dispatched_at=None, lease_expires_at=None)
                .returning(m.id)
            )
        )
        session.commit()
        return run_ids

    def to_dispatch(
        self, session: Session, *, now: datetime, grace: timedelta, resend_after: timedelta
    ) -> list[int]:
        """Queued rows that no queue holds: never sent (enqueue failed after commit), or sent
        so long ago that the message must have been lost."""
        m = self.model
        query = select(m.id).where(
            m.status == RunStatus.QUEUED.value,
            or_(
                (m.dispatched_at.is_(None)) & (m.created_at < now - grace),
                m.dispatched_at < now - resend_after,
            ),
        )
        return list(session.scalars(query.order_by(m.id)))
