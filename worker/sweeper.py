"""The sweeper: no run is lost, whatever crashed.

A run still "running" long after the time limit has lost its worker (a
killed process, a lost machine) and goes back to the queue; a run "queued"
but never handed to a queue (the enqueue failed after the commit) is sent.
Sending twice is harmless, because the job claims its run before working.
Raw files that no recording names (left by a crash between a delete's commit
and its file removal, or between an upload's write and its commit) are removed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.analysis import service as runs
from app.core.db import utcnow
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepReport:
    requeued: tuple[int, ...]
    dispatched: tuple[int, ...]
    removed_files: int = 0


def sweep(
    sessions: sessionmaker[Session],
    send: Callable[[list[int]], list[int]],
    *,
    stuck_after: timedelta,
    dispatch_grace: timedelta,
    store: RawFileStore | None = None,
    orphan_grace: timedelta = timedelta(hours=1),
    now: datetime | None = None,
) -> SweepReport:
    """Requeue stuck runs, then ``send`` every run that no queue holds; with a ``store``,
    also delete raw files older than ``orphan_grace`` that no recording names.

    ``send`` dispatches run ids and returns those it handed over.
    """
    now = now or utcnow()
    with sessions() as session:
        requeued = runs.requeue_stuck_runs(session, running_since_before=now - stuck_after)
        pending = runs.runs_to_dispatch(
            session, now=now, grace=dispatch_grace, resend_after=stuck_after
        )
    if requeued:
        log.warning("requeued analysis runs stuck in 'running': %s", requeued)
    dispatched = send(pending) if pending else []
    removed = 0
    if store is not None:
        with sessions() as session:
            referenced = set(session.scalars(select(Recording.storage_key)))
        removed = store.remove_unreferenced(referenced, older_than_s=orphan_grace.total_seconds())
    return SweepReport(
        requeued=tuple(requeued), dispatched=tuple(dispatched), removed_files=removed
    )
