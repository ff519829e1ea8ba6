"""The sweeper's pass over simulation runs: no simulation is lost, whatever crashed.

As for analyses: a row still "running" long after the time limit has lost its worker
and goes back to the queue (or fails after three attempts); a row "queued" that no
queue holds is sent again. Sending twice is harmless: the job claims its row first.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from datetime import datetime, timedelta

from sqlalchemy.orm import Session, sessionmaker

from app.core.db import utcnow
from app.simulations.service import LIFECYCLE

log = logging.getLogger(__name__)


def sweep_simulations(
    sessions: sessionmaker[Session],
    send: Callable[[list[int]], list[int]],
    *,
    stuck_after: timedelta,
    dispatch_grace: timedelta,
    now: datetime | None = None,
) -> tuple[list[int], list[int]]:
    """Requeue stuck simulations, then ``send`` those no queue holds; (requeued, sent)."""
    now = now or utcnow()
    with sessions() as session:
        requeued = LIFECYCLE.requeue_stuck(session, running_since_before=now - stuck_after)
        pending = LIFECYCLE.to_dispatch(
            session, now=now, grace=dispatch_grace, resend_after=stuck_after
        )
    if requeued:
        log.warning("requeued simulation runs stuck in 'running': %s", requeued)
    return requeued, (send(pending) if pending else [])
