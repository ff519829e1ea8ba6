"""The heartbeat of a running attempt: a thread that renews the attempt's lease on its row.

It beats on its own, whatever the job computes (a long solver call reports no progress
for minutes), so a lease runs out only when the worker process is gone or cannot reach
the database; the sweeper then requeues the row. It stops when the job ends, or when
the row is no longer its attempt's (a lost lease already requeued it).
"""

from __future__ import annotations

import logging
import threading
from datetime import timedelta
from types import TracebackType
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.jobs.lifecycle import RunLifecycle

log = logging.getLogger(__name__)

# Beats per lease: a lease survives several missed beats (a busy database, a slow host).
BEATS_PER_LEASE = 6


class Heartbeat:
    """``with Heartbeat(...)``: the attempt's lease is renewed while the block runs."""

    def __init__(
        self,
        lifecycle: RunLifecycle[Any],
        sessions: sessionmaker[Session],
        run_id: int,
        attempt: int,
        lease: timedelta,
    ) -> None:
        self.lifecycle = lifecycle
        self.sessions = sessions
        self.run_id = run_id
        self.attempt = attempt
        self.lease = lease
        self.interval_s = lease.total_seconds() / BEATS_PER_LEASE
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._beat, name=f"chamberlab-heartbeat-{run_id}", daemon=True
        )

    def _beat(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                with self.sessions() as session:
                    own = self.lifecycle.renew_lease(session, self.run_id, self.attempt, self.lease)
            except Exception:  # the database is away: the next beat tries again
                log.warning("could not renew the lease of run %s", self.run_id)
                continue
            if not own:
                return  # finished, or requeued after a lost lease: nothing left to hold

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._stop.set()
        self._thread.join(timeout=self.interval_s + 5)
