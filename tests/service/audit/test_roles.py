"""The database role model, on the real PostgreSQL: migrations run as an owner role, the
service as a runtime role that may read and add audit rows and do nothing else to them."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from dataclasses import dataclass

import psycopg
import pytest
from sqlalchemy import create_engine, pool, text
from sqlalchemy.exc import DBAPIError, ProgrammingError

from app.audit.service import record_event
from app.core.config import load_settings
from app.core.db import dispose_engines, session_factory
from app.core.migrate import migrate_settings, upgrade_database
from tests.support.services import (
    POSTGRES_ADMIN_DB,
    POSTGRES_HOST,
    POSTGRES_PORT,
    ensure_postgres,
    postgres_url,
    require,
)


@dataclass(frozen=True)
class RoleDatabase:
    name: str
    owner_url: str
    runtime_url: str
    runtime_role: str


def _admin(statement: str) -> None:
    with psycopg.connect(
        postgres_url(POSTGRES_ADMIN_DB, driver="postgresql"), autocommit=True
    ) as c:
        c.execute(statement)


@pytest.fixture
def role_db() -> Iterator[RoleDatabase]:
    """A scratch database owned by a fresh owner role, and a fresh runtime role beside it."""
    require(ensure_postgres(), "PostgreSQL")
    tag = uuid.uuid4().hex[:10]
    owner, runtime, name = f"cl_owner_{tag}", f"cl_runtime_{tag}", f"chamberlab_roles_{tag}"
    _admin(f"CREATE ROLE {owner} LOGIN")
    _admin(f"CREATE ROLE {runtime} LOGIN")
    _admin(f"CREATE DATABASE {name} OWNER {owner}")
    base = f"postgresql+psycopg://{{}}@{POSTGRES_HOST}:{POSTGRES_PORT}/{name}"
    try:
        yield RoleDatabase(name, base.format(owner), base.format(runtime), runtime)
    finally:
        dispose_engines()
        _admin(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        _admin(f"DROP ROLE IF EXISTS {runtime}")
        _admin(f"DROP ROLE IF EXISTS {owner}")


def migrated(role_db: RoleDatabase) -> None:
    settings = load_settings(
        database_url=role_db.runtime_url, migration_database_url=role_db.owner_url
    )
    assert migrate_settings(settings) == role_db.runtime_role


def run(url: str, statement: str) -> None:
    engine = create_engine(url, poolclass=pool.NullPool)
    try:
        with engine.begin() as connection:
            connection.execute(text(statement))
    finally:
        engine.dispose()


def test_the_runtime_role_may_read_and_add_audit_rows_and_nothing_more(
    role_db: RoleDatabase,
) -> None:
    migrated(role_db)
    with session_factory(role_db.runtime_url)() as session:
        record_event(session, actor=None, action="view", entity_type="patient", entity_id=1)
        session.commit()
    run(role_db.runtime_url, "SELECT count(*) FROM audit_event")
    run(
        role_db.runtime_url,
        "INSERT INTO user_account (email, name, is_active, password_hash, "
        "password_must_change, created_at) VALUES ('a@b.c', 'A', true, 'x', false, now())",
    )
    for statement in (
        "UPDATE audit_event SET detail = 'x'",
        "DELETE FROM audit_event",
        "TRUNCATE audit_event",
        "ALTER TABLE audit_event DISABLE TRIGGER USER",
        "DROP TRIGGER audit_event_append_only ON audit_event",
        "DROP TABLE audit_event",
        "UPDATE alembic_version SET version_num = '0001'",
    ):
        with pytest.raises(ProgrammingError, match=r"permission denied|must be owner"):
            run(role_db.runtime_url, statement)


def test_the_owner_too_is_refused_truncate_by_the_trigger(role_db: RoleDatabase) -> None:
    migrated(role_db)
    run(role_db.owner_url, "INSERT INTO audit_event (occurred_at, action, entity_type) "
        "VALUES (now(), 'view', 'patient')")  # fmt: skip
    with pytest.raises(DBAPIError, match="append-only"):
        run(role_db.owner_url, "TRUNCATE audit_event")


def test_one_role_for_both_grants_nothing(role_db: RoleDatabase) -> None:
    settings = load_settings(database_url=role_db.owner_url)
    assert migrate_settings(settings) is None
    upgrade_database(role_db.owner_url)  # already at head: nothing to do
