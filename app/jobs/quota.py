"""A user's share of a queue: how many of their jobs may wait or run on it at once.

The simulation workers are few and every clinician shares them; a simulation or a
treatment plan holds one for minutes. The quota counts every job kind sent to the queue,
so that asking for plans instead of simulations gives no way around it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from app.core.errors import DomainError
from app.identity.models import User
from app.jobs.kind import JobKind
from app.jobs.lifecycle import RunLifecycle


class QueueQuotaError(DomainError, status_code=429, code="too_many_simulations"):
    """A user already has as many jobs waiting or running on a queue as one may."""


@dataclass(frozen=True)
class QueueQuota:
    """At most ``limit`` unfinished rows of one user over ``lifecycles`` (the kinds of one
    queue)."""

    lifecycles: tuple[RunLifecycle[Any], ...]
    limit: int

    @staticmethod
    def of(kinds: tuple[JobKind, ...], queue: str, limit: int) -> QueueQuota:
        tables = {kind.lifecycle.model: kind.lifecycle for kind in kinds if kind.queue == queue}
        return QueueQuota(tuple(tables.values()), limit)

    def check(self, session: Session, user: User) -> None:
        """Refuse (429) one more job of ``user`` when ``limit`` of theirs are unfinished."""
        unfinished = sum(lifecycle.unfinished_of(session, user.id) for lifecycle in self.lifecycles)
        if unfinished >= self.limit:
            raise QueueQuotaError(
                f"you already have {unfinished} simulations or treatment plans queued or "
                f"running (at most {self.limit} at a time); wait until one has finished, "
                "then ask again"
            )
