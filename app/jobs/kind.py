"""A kind of background job: which rows it works on, what it computes, where it runs.

Each kind is declared in its own domain (``app/analysis/job.py``,
``app/simulations/job.py``) and listed once in ``app/job_kinds.py``; the dispatcher,
the sweeper, the Celery configuration and the worker's tasks are built from that list,
and the runner (``runner.py``) runs any kind, so a new kind is one module in its domain
plus one entry there.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import timedelta
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.jobs.lifecycle import DEFAULT_LEASE, RunLifecycle
from app.recordings.storage import RawFileStore

# Pauses before each retry of a database step after the claim (about a minute in all).
DATABASE_RETRY_DELAYS_S = (0.5, 1.0, 2.0, 4.0, 8.0, 15.0, 30.0)
# Between the soft limit (the job records its failure) and the hard one (it is killed).
HARD_LIMIT_GRACE_MIN_S = 2
HARD_LIMIT_GRACE_MAX_S = 30

Progress = Callable[[float], None]


@dataclass(frozen=True)
class JobContext:
    """What a job needs from its surroundings: a database, the raw-file store, and how long
    a claim holds its row without a heartbeat."""

    sessions: sessionmaker[Session]
    store: RawFileStore
    retry_delays_s: Sequence[float] = field(default=DATABASE_RETRY_DELAYS_S)
    lease: timedelta = DEFAULT_LEASE


@dataclass(frozen=True)
class TimeLimits:
    """The soft limit lets a job record its failure; the hard limit kills it shortly after."""

    soft_s: int
    hard_s: int

    @classmethod
    def with_grace(cls, soft_s: int) -> TimeLimits:
        grace = min(HARD_LIMIT_GRACE_MAX_S, max(HARD_LIMIT_GRACE_MIN_S, soft_s // 10))
        return cls(soft_s, soft_s + grace)


@dataclass(frozen=True)
class Queued:
    """Rows of ``kind`` that were committed as queued and are to be handed over."""

    kind: JobKind
    row_ids: tuple[int, ...]


# After a row succeeded: the follow-up's rows, committed as queued (or none).
FollowUp = Callable[[sessionmaker[Session], Settings, int], Sequence[Queued]]


@dataclass(frozen=True)
class JobKind:
    """One kind of job that runs claimed rows (analyses, simulations).

    ``compute`` is the plain job function: it reads the row ``row_id`` and returns the JSON
    that ``record_success`` stores; an error in ``final_errors`` is the input's fault and
    fails the row for good. The row lives in ``lifecycle``'s table; ``task`` is the Celery
    task's name and ``queue`` the queue it is sent to (by name, before the deployment's
    prefix); ``time_limits`` come from the settings; ``follow_up`` queues what the site
    asks for after a success.
    """

    name: str  # "analysis", in logs
    noun: str  # "analysis run", in log lines and messages
    activity: str  # "analysing", in the message of an unexpected failure
    task: str
    queue: str
    lifecycle: RunLifecycle[Any]
    compute: Callable[[int, JobContext, Progress], dict[str, Any]]
    record_success: Callable[[Session, int, int, dict[str, Any]], bool]
    final_errors: tuple[type[BaseException], ...]
    too_long: str  # the message when the soft time limit is reached
    version: Mapping[str, str]  # the code version stored with a failure
    time_limits: Callable[[Settings], TimeLimits]
    follow_up: FollowUp | None = None

    def then(self, follow_up: FollowUp) -> JobKind:
        """This kind, with ``follow_up`` after each succeeded row."""
        return replace(self, follow_up=follow_up)

    def queued(self, *row_ids: int) -> Queued:
        return Queued(self, row_ids)
