"""Alembic environment: the service's models are the target of every migration."""

from __future__ import annotations

from alembic import context
from sqlalchemy import create_engine, pool

from app.core.config import get_settings
from app.core.migrate import runtime_role_of
from app.tables import schema

target_metadata = schema()  # every table, so that autogenerate sees the whole schema


def database_url() -> str:
    return context.config.attributes.get("database_url") or get_settings().migration_url


if "runtime_role" not in context.config.attributes:  # the plain `alembic` command
    context.config.attributes["runtime_role"] = runtime_role_of(get_settings().database_url)


def run_migrations_offline() -> None:
    context.configure(
        url=database_url(),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=database_url().startswith("sqlite"),
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    url = database_url()
    engine = create_engine(url, poolclass=pool.NullPool)
    with engine.connect() as connection:
        context.configure(
            connection=connection,
            target_metadata=target_metadata,
            render_as_batch=url.startswith("sqlite"),
            compare_type=True,
        )
        with context.begin_transaction():
            context.run_migrations()
    engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
