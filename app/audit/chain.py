"""The audit trail's hash chain: each row's HMAC covers the previous row's digest and its own
content, so that a row changed, removed or slipped in is found by ``chamberlab audit verify``.

The key (``CHAMBERLAB_AUDIT_KEY``) is kept apart from the database and from the session
secret: whoever can rewrite the table but does not hold the key cannot forge the chain. The
embedded SQLite mode without a key uses a random key of its own, kept in ``audit.key``
beside the database file (owner-only).

Rows join the chain in one order across every server process: the transaction that writes
audit rows first takes the chain's lock (a transaction-scoped advisory lock on PostgreSQL,
SQLite's write lock there), reads the last digest and holds the lock until it ends, so
that ids and links follow one sequence.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, event, inspect, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, UOWTransaction

from app.audit.models import AuditEvent
from app.core.config import Settings, load_settings
from app.core.db import utcnow

GENESIS = "0" * 64
# pg_advisory_xact_lock's key for the chain: any constant that nothing else locks.
CHAIN_LOCK_KEY = 0x636C_6175_6469_74  # "claudit"
LOCAL_KEY_FILE = "audit.key"
# The columns a row's digest covers, in order (its id is not one: the chain orders the rows).
CONTENT_COLUMNS = (
    "occurred_at",
    "actor_id",
    "action",
    "entity_type",
    "entity_id",
    "patient_id",
    "old",
    "new",
    "detail",
    "query",
)
# Columns added after the chain began: a row's digest covers them only where they hold a
# value, so that the rows written before them keep their digests.
LATER_COLUMNS = frozenset({"query"})

_keys: dict[str, bytes] = {}


def _url_key(database_url: str) -> str:
    return make_url(database_url).render_as_string(hide_password=False)


def local_key_path(database_url: str) -> Path | None:
    """Where the embedded SQLite database keeps its own audit key (None: in memory)."""
    url = make_url(database_url)
    if url.get_backend_name() != "sqlite" or not url.database or url.database == ":memory:":
        return None
    return Path(url.database).parent / LOCAL_KEY_FILE


def _local_key(database_url: str) -> bytes:
    path = local_key_path(database_url)
    if path is None:
        return _keys.setdefault(":memory:", secrets.token_bytes(32))
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return path.read_bytes().strip()
    with os.fdopen(descriptor, "wb") as handle:
        handle.write(secrets.token_urlsafe(32).encode("ascii"))
    return path.read_bytes().strip()


def audit_key(settings: Settings) -> bytes:
    """The chain's key: the configured one, else (embedded SQLite only) the local one."""
    if settings.audit_key is not None:
        return settings.audit_key.get_secret_value().encode("utf-8")
    return _local_key(settings.database_url)


def use_audit_key(settings: Settings) -> None:
    """Sign the audit rows written to ``settings.database_url`` with ``settings``' key."""
    _keys[_url_key(settings.database_url)] = audit_key(settings)


def key_for(database_url: str) -> bytes:
    """The key for a database: as registered by the app, else from the environment."""
    name = _url_key(database_url)
    if name not in _keys:
        _keys[name] = audit_key(load_settings(database_url=database_url))
    return _keys[name]


def _json_content(value: Any) -> Any:
    if isinstance(value, datetime):
        return value.astimezone(UTC).isoformat()
    return value


def canonical_content(row: Mapping[str, Any]) -> str:
    """The row's content as the digest sees it: one JSON text, keys sorted, times in UTC;
    a later column (``LATER_COLUMNS``) only where it is not NULL."""
    values = {
        name: _json_content(row.get(name))
        for name in CONTENT_COLUMNS
        if name not in LATER_COLUMNS or row.get(name) is not None
    }
    return json.dumps(values, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def row_digest(key: bytes, prev_digest: str, row: Mapping[str, Any]) -> str:
    message = f"{prev_digest}\n{canonical_content(row)}".encode()
    return hmac.new(key, message, hashlib.sha256).hexdigest()


def lock_chain(connection: Connection) -> str:
    """Take the chain's lock until this transaction ends; the digest its next row links to."""
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": CHAIN_LOCK_KEY})
    elif connection.dialect.name == "sqlite":
        # A write that changes nothing takes SQLite's write lock (one writer at a time).
        connection.execute(text("UPDATE audit_event SET id = id WHERE 0"))
    last = connection.scalar(
        select(AuditEvent.digest)
        .where(AuditEvent.digest.is_not(None))
        .order_by(AuditEvent.id.desc())
        .limit(1)
    )
    return last or GENESIS


def seal_rows(connection: Connection, rows: Iterable[dict[str, Any]]) -> None:
    """Give each row (in the order they will be inserted) its time, link and digest."""
    key = key_for(connection.engine.url.render_as_string(hide_password=False))
    prev = lock_chain(connection)
    for row in rows:
        if row.get("occurred_at") is None:
            row["occurred_at"] = utcnow()
        row["prev_digest"] = prev
        row["digest"] = prev = row_digest(key, prev, row)


def _seal_new_events(session: Session, _context: UOWTransaction, _instances: object) -> None:
    """Before a flush: link the audit rows it will insert, in their insertion order."""
    pending = [obj for obj in session.new if isinstance(obj, AuditEvent)]
    if not pending:
        return
    pending.sort(key=lambda obj: inspect(obj).insert_order or 0)
    rows = [{name: getattr(obj, name) for name in CONTENT_COLUMNS} for obj in pending]
    seal_rows(session.connection(), rows)
    for obj, row in zip(pending, rows, strict=True):
        obj.occurred_at = row["occurred_at"]
        obj.prev_digest = row["prev_digest"]
        obj.digest = row["digest"]


event.listen(Session, "before_flush", _seal_new_events)


@dataclass(frozen=True)
class ChainReport:
    """What a walk along the chain found: rows checked, rows from before it, the first break."""

    checked: int
    before_chain: int
    head: str
    broken_at: int | None = None
    problem: str | None = None

    @property
    def intact(self) -> bool:
        return self.broken_at is None


def verify_chain(connection: Connection, key: bytes) -> ChainReport:
    """Walk every audit row of the database in id order (see ``verify_rows``)."""
    columns = [AuditEvent.id, AuditEvent.prev_digest, AuditEvent.digest] + [
        getattr(AuditEvent, name) for name in CONTENT_COLUMNS
    ]
    rows = connection.execution_options(yield_per=1000).execute(
        select(*columns).order_by(AuditEvent.id)
    )
    return verify_rows((dict(row) for row in rows.mappings()), key)


def verify_rows(rows: Iterable[Mapping[str, Any]], key: bytes) -> ChainReport:
    """Walk audit rows in id order; stop at the first that does not link or match."""
    checked = before_chain = 0
    prev: str | None = None
    for row in rows:
        if row.get("digest") is None and prev is None:
            before_chain += 1
            continue
        expected_prev = prev or GENESIS
        problem = None
        if row.get("digest") is None:
            problem = "it carries no digest: it was written around the chain"
        elif row.get("prev_digest") != expected_prev:
            problem = (
                "its link does not match the digest of the row before it: a row before it "
                "was removed, changed or inserted"
            )
        elif not hmac.compare_digest(row["digest"], row_digest(key, expected_prev, row)):
            problem = (
                "its content does not match its digest: it was changed after it was written "
                "(or CHAMBERLAB_AUDIT_KEY is not the key it was written with)"
            )
        if problem is not None:
            return ChainReport(checked, before_chain, expected_prev, row["id"], problem)
        prev = row["digest"]
        checked += 1
    return ChainReport(checked, before_chain, prev or GENESIS)
