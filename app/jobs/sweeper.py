"""The sweeper: no job is lost, whatever crashed, and no raw file outlives its recording.

For every kind of job: a row still "running" whose lease has expired has lost its
worker (a killed process, a lost machine: its heartbeat stopped) and goes back to the
queue, whatever the job's time limit, or fails once it
has been interrupted ``MAX_ATTEMPTS`` times; a row "queued" that no queue holds (the
enqueue failed after the commit, or the message was lost) is sent again. Sending twice
is harmless, because the job claims its row before working. Then the raw files that no
recording names (left by a crash between a delete's commit and its file removal, or
between an upload's write and its commit) are removed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from functools import partial

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.core.db import utcnow
from app.jobs.kind import JobKind
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore

log = logging.getLogger(__name__)

# A fresh file without a row may be an upload in progress (written before its commit).
ORPHAN_GRACE = timedelta(hours=1)


@dataclass(frozen=True)
class KindSweep:
    """What one pass did to the rows of one kind of job."""

    requeued: tuple[int, ...]
    dispatched: tuple[int, ...]


@dataclass(frozen=True)
class SweepReport:
    """What one pass did: per kind of job (by name), and the orphan raw files it removed."""

    kinds: dict[str, KindSweep] = field(default_factory=dict)
    removed_files: int = 0


def sweep_kind(
    kind: JobKind,
    sessions: sessionmaker[Session],
    send: Callable[[list[int]], list[int]],
    *,
    stuck_after: timedelta,
    dispatch_grace: timedelta,
    now: datetime | None = None,
) -> KindSweep:
    """Requeue the kind's stuck rows, then ``send`` every row of it that no queue holds.

    A running row is stuck once its lease has expired (or, claimed without a lease, once
    it has run longer than ``stuck_after``). ``send`` dispatches row ids and returns those
    it handed over; a row sent longer than ``stuck_after`` ago and still queued is sent
    again.
    """
    now = now or utcnow()
    with sessions() as session:
        requeued = kind.lifecycle.requeue_stuck(
            session, running_since_before=now - stuck_after, now=now
        )
        pending = kind.lifecycle.to_dispatch(
            session, now=now, grace=dispatch_grace, resend_after=stuck_after
        )
    if requeued:
        log.warning("requeued %ss stuck in 'running': %s", kind.noun, requeued)
    dispatched = send(pending) if pending else []
    return KindSweep(requeued=tuple(requeued), dispatched=tuple(dispatched))


def remove_orphan_files(
    sessions: sessionmaker[Session], store: RawFileStore, *, older_than: timedelta
) -> int:
    """Delete the raw files older than ``older_than`` that no recording names; how many."""
    with sessions() as session:
        referenced = set(session.scalars(select(Recording.storage_key)))
    return store.remove_unreferenced(referenced, older_than_s=older_than.total_seconds())


def sweep(
    kinds: Sequence[JobKind],
    sessions: sessionmaker[Session],
    send: Callable[[JobKind, list[int]], list[int]],
    *,
    stuck_after: Callable[[JobKind], timedelta],
    dispatch_grace: timedelta,
    store: RawFileStore | None = None,
    orphan_grace: timedelta = ORPHAN_GRACE,
    now: datetime | None = None,
) -> SweepReport:
    """One pass over every kind (``stuck_after(kind)``: when its running rows count as
    lost), then, with a ``store``, over the raw files."""
    now = now or utcnow()
    swept = {
        kind.name: sweep_kind(
            kind,
            sessions,
            partial(send, kind),
            stuck_after=stuck_after(kind),
            dispatch_grace=dispatch_grace,
            now=now,
        )
        for kind in kinds
    }
    removed = 0 if store is None else remove_orphan_files(sessions, store, older_than=orphan_grace)
    return SweepReport(kinds=swept, removed_files=removed)
