"""Every refused request (401, 403) is written to the audit log: who (when known), the
method, the route and the status; never the query string, whose values may identify."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from fastapi import Request
from sqlalchemy.exc import SQLAlchemyError
from starlette.concurrency import run_in_threadpool

from app.audit.service import record_read
from app.core.db import session_factory
from app.core.errors import DomainError

logger = logging.getLogger("chamberlab.audit")

REFUSED_STATUSES = frozenset({401, 403})
# Refused log-ins are audited by the log-in itself ("login_failed"): one row each.
AUDITED_BY_THE_ROUTE = ("/auth/login",)


@dataclass(frozen=True)
class KnownActor:
    id: int


def _record(database_url: str, actor_id: int | None, detail: str) -> None:
    with session_factory(database_url)() as session:
        actor = None if actor_id is None else KnownActor(actor_id)
        record_read(session, actor=actor, entity_type="request", route=detail, action="refused")
        session.commit()


async def audit_refusal(request: Request, error: DomainError) -> None:
    """Write the refusal's row; a database that cannot take it is logged, the answer stays."""
    path = request.url.path
    if error.status_code not in REFUSED_STATUSES or path.endswith(AUDITED_BY_THE_ROUTE):
        return
    actor_id = getattr(request.state, "user_id", None)
    detail = f"{request.method} {path} -> {error.status_code}"
    try:
        await run_in_threadpool(_record, request.app.state.settings.database_url, actor_id, detail)
    except SQLAlchemyError as failure:
        logger.error("the refusal of %s could not be audited: %s", detail, failure)
