"""Database engine, sessions and the declarative base of every model."""

from __future__ import annotations

from collections.abc import Collection
from datetime import UTC, datetime
from typing import Any, ClassVar, TypeVar

from sqlalchemy import (
    JSON,
    ColumnElement,
    DateTime,
    Engine,
    Integer,
    MetaData,
    Select,
    Text,
    any_,
    bindparam,
    cast,
    create_engine,
    event,
    func,
    literal,
    select,
)
from sqlalchemy.dialects.postgresql import ARRAY, JSONB
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker
from sqlalchemy.types import TypeDecorator

from app.core.config import get_settings
from app.core.errors import NotFoundError

# Stable constraint names, so that Alembic autogenerate compares like with like.
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


ModelT = TypeVar("ModelT")

# JSONB on PostgreSQL, so that exports and queries reach into stored documents without
# re-parsing them.
JsonDocument = JSON().with_variant(JSONB(), "postgresql")


def utcnow() -> datetime:
    return datetime.now(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """``DateTime(timezone=True)`` that always returns aware UTC datetimes.

    SQLite keeps no zone, so values are normalised to UTC on the way in and
    marked UTC on the way out; naive datetimes are refused rather than guessed.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given; timestamps must carry a time zone")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            return value.replace(tzinfo=UTC)
        return value if value.tzinfo is UTC else value.astimezone(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map: ClassVar[dict[Any, Any]] = {datetime: UtcDateTime()}


def _enable_sqlite_foreign_keys(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


_engines: dict[str, Engine] = {}

# A server that is down or restarting answers "not now" within this, instead of hanging a request.
CONNECT_TIMEOUT_S = 5


def _new_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        engine = create_engine(
            url, pool_pre_ping=True, connect_args={"check_same_thread": False, "timeout": 30}
        )
        event.listen(engine, "connect", _enable_sqlite_foreign_keys)
        return engine
    # pre-ping: after a database restart the pool replaces its dead connections by itself.
    # Sessions in UTC: every stored moment is read back as UTC anyway (UtcDateTime), and
    # the driver converts into a named server zone ("Etc/UTC", "Europe/Berlin") through
    # zoneinfo, row by row.
    return create_engine(
        url,
        pool_pre_ping=True,
        connect_args={"connect_timeout": CONNECT_TIMEOUT_S, "options": "-c TimeZone=UTC"},
    )


def get_engine(database_url: str | None = None) -> Engine:
    """The engine for ``database_url`` (default: the configured one), one per URL."""
    url = database_url or get_settings().database_url
    if url not in _engines:
        _engines[url] = _new_engine(url)
    return _engines[url]


def dispose_engines() -> None:
    """Close every pooled connection (tests dropping their databases; forked workers)."""
    for engine in _engines.values():
        engine.dispose()
    _engines.clear()


def session_factory(database_url: str | None = None) -> sessionmaker[Session]:
    return sessionmaker(bind=get_engine(database_url), expire_on_commit=False)


def get_or_404(session: Session, model: type[ModelT], entity_id: int, label: str) -> ModelT:
    """The row of ``model`` with ``entity_id``, or NotFoundError naming it ``label``."""
    row = session.get(model, entity_id)
    if row is None:
        raise NotFoundError(f"{label} {entity_id} not found")
    return row


def count_rows(session: Session, query: Select[Any]) -> int:
    """How many rows ``query`` matches, ignoring any limit and offset it will be given."""
    return session.scalar(select(func.count()).select_from(query.subquery())) or 0


def _ids_text(ids: Collection[int]) -> str:
    return "{" + ",".join(str(int(value)) for value in ids) + "}"


def among_ids(session: Session, column: Any, ids: Collection[int]) -> ColumnElement[bool]:
    """``column IN ids``; on PostgreSQL as ``= ANY('{1,2,…}'::integer[])``, one parameter.

    A placeholder per id is rendered by SQLAlchemy and parsed by the driver anew on
    every call, and the driver's list adapter checks each element in Python: for the
    few hundred ids of a list page either costs more than the query itself.
    """
    if session.get_bind().dialect.name == "postgresql":
        return column == any_(cast(literal(_ids_text(ids), Text), ARRAY(Integer)))
    return column.in_(ids)


def among_bound_ids(dialect_name: str, column: Any, name: str) -> ColumnElement[bool]:
    """``among_ids`` for a statement built once per dialect, its ids given at execution
    under ``name`` as ``bound_ids`` makes them: building a large statement anew on every
    request cost more than running it."""
    if dialect_name == "postgresql":
        return column == any_(cast(bindparam(name, type_=Text), ARRAY(Integer)))
    return column.in_(bindparam(name, expanding=True))


def bound_ids(dialect_name: str, ids: Collection[int]) -> str | list[int]:
    """The value of an ``among_bound_ids`` parameter."""
    return _ids_text(ids) if dialect_name == "postgresql" else [int(value) for value in ids]
