"""Running the Alembic migrations from code (``chamberlab migrate``, embedded start, tests)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import create_engine, pool
from sqlalchemy.engine import make_url

from app.core.config import Settings
from app.core.errors import ConfigurationError

MIGRATIONS_DIR = Path(__file__).resolve().parents[2] / "migrations"


def head_revision(database_url: str) -> str:
    """The one schema revision this release's migrations end at."""
    heads = ScriptDirectory.from_config(alembic_config(database_url)).get_heads()
    if len(heads) != 1:
        raise ConfigurationError(f"the migrations have {len(heads)} heads; expected one")
    return heads[0]


def current_revisions(database_url: str) -> set[str]:
    """The revisions the database is at (empty for a database never migrated)."""
    engine = create_engine(database_url, poolclass=pool.NullPool)
    try:
        with engine.connect() as connection:
            return set(MigrationContext.configure(connection).get_current_heads())
    finally:
        engine.dispose()


def runtime_role_of(database_url: str) -> str | None:
    """The PostgreSQL role the service connects as (None on SQLite, or when the URL names none)."""
    url = make_url(database_url)
    return None if url.get_backend_name() == "sqlite" else url.username


def alembic_config(database_url: str, *, runtime_role: str | None = None) -> Config:
    """An Alembic configuration for ``database_url``, independent of the working directory;
    ``runtime_role`` is granted what the service needs (see migration 0005)."""
    config = Config(attributes={"database_url": database_url, "runtime_role": runtime_role})
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    return config


def upgrade_database(
    database_url: str, revision: str = "head", *, runtime_role: str | None = None
) -> None:
    command.upgrade(alembic_config(database_url, runtime_role=runtime_role), revision)


def downgrade_database(
    database_url: str, revision: str = "base", *, runtime_role: str | None = None
) -> None:
    command.downgrade(alembic_config(database_url, runtime_role=runtime_role), revision)


def migrate_settings(settings: Settings) -> str | None:
    """``chamberlab migrate``: upgrade as the owner role, granting the runtime role its rights.

    The runtime role when it differs from the owner's, else None (nothing was granted).
    """
    role = runtime_role_of(settings.database_url)
    owner = runtime_role_of(settings.migration_url)
    ensure_sqlite_directory(settings.migration_url)
    upgrade_database(settings.migration_url, runtime_role=role)
    return role if role is not None and role != owner else None


def ensure_schema_current(database_url: str) -> None:
    """Refuse to serve a database that ``chamberlab migrate`` has not brought up to date.

    Production migrates as an explicit step; a process started before it (or
    against the wrong database) stops here with the remedy, not with errors
    on its first requests.
    """
    expected = set(ScriptDirectory.from_config(alembic_config(database_url)).get_heads())
    current = current_revisions(database_url)
    if current != expected:
        state = f"at revision {', '.join(sorted(current))}" if current else "not created"
        raise ConfigurationError(
            f"the database schema is {state}; this release needs revision "
            f"{', '.join(sorted(expected))}: run `chamberlab migrate` first"
        )


def ensure_sqlite_directory(database_url: str) -> None:
    """Create the directory of a SQLite database file, owner-only (nothing for other databases)."""
    url = make_url(database_url)
    if url.get_backend_name() == "sqlite" and url.database and url.database != ":memory:":
        Path(url.database).parent.mkdir(mode=0o700, parents=True, exist_ok=True)


def prepare_database(settings: Settings) -> None:
    """The embedded SQLite database builds itself; any other must already be migrated."""
    if settings.is_sqlite:
        ensure_sqlite_directory(settings.database_url)
        upgrade_database(settings.database_url)
    else:
        ensure_schema_current(settings.database_url)
