"""SQL pieces of the export that PostgreSQL and SQLite spell differently.

The export is computed in the database, so that a large cohort streams at
the database's pace rather than Python's: values are extracted from the
stored JSON, dates turned into day counts, lists joined and text made safe
for spreadsheets, all in SQL.
"""

from __future__ import annotations

import re
import sqlite3
from typing import Any

from sqlalchemy import Float, Integer, SQLColumnExpression, String, case, event, func, literal
from sqlalchemy.ext.compiler import compiles
from sqlalchemy.pool import Pool
from sqlalchemy.sql import ColumnElement
from sqlalchemy.sql.expression import FunctionElement
from sqlalchemy.types import TypeEngine

from app.core.units import SECONDS_PER_DAY

# A text cell starting with one of these would be read as a formula (a tab or
# carriage return is skipped by some spreadsheets before they look).
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
# Where a spreadsheet may begin a new cell inside a text: after either separator
# (German and French Excel split on ';'), a quote or a line break.
CELL_BOUNDARIES = (",", ";", '"', "\n", "\r")
DAYS_DECIMALS = 3


def _sqlite_path(path: tuple[str | int, ...]) -> str:
    return "$" + "".join(f"[{p}]" if isinstance(p, int) else f'."{p}"' for p in path)


def _postgres_path(path: tuple[str | int, ...]) -> str:
    return "{" + ",".join(str(p) for p in path) + "}"


class _AtJsonPath(FunctionElement):
    """Something read at ``path`` inside the JSON ``column``.

    Not cached: the statement cache key would not include ``path``, and two
    statements differing only in a path must never share compiled SQL.
    """

    inherit_cache = False

    def __init__(self, column: SQLColumnExpression[Any], path: tuple[str | int, ...]):
        self.path = path
        super().__init__(column)


class JsonPart(_AtJsonPath):
    """The JSON value (object or array) at ``path``, as JSON."""

    inherit_cache = False

    def __init__(self, column: ColumnElement[Any], path: tuple[str | int, ...]):
        super().__init__(column, path)
        self.type = column.type


@compiles(JsonPart, "postgresql")
def _json_part_pg(element: JsonPart, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    return f"(CAST({column} AS jsonb) #> '{_postgres_path(element.path)}')"


class JsonValue(_AtJsonPath):
    """The scalar at ``path`` inside a JSON column, as ``type_`` (NULL where absent)."""

    inherit_cache = False

    def __init__(
        self, column: SQLColumnExpression[Any], path: tuple[str | int, ...], type_: TypeEngine[Any]
    ):
        super().__init__(column, path)
        self.type = type_


@compiles(JsonValue, "postgresql")
def _json_value_pg(element: JsonValue, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    text = f"(CAST({column} AS jsonb) #>> '{_postgres_path(element.path)}')"
    if isinstance(element.type, Float):
        return f"CAST({text} AS double precision)"
    if isinstance(element.type, String):
        return text
    return f"CAST({text} AS {compiler.dialect.type_compiler_instance.process(element.type)})"


# SQLite's json_extract returns JSON parts as JSON and scalars as SQL values.
@compiles(JsonPart, "sqlite")
@compiles(JsonValue, "sqlite")
def _json_extract_sqlite(element: _AtJsonPath, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    return f"json_extract({column}, '{_sqlite_path(element.path)}')"


class JsonJoin(_AtJsonPath):
    """The items of the JSON array at ``path``, joined with ``separator`` (NULL if absent)."""

    inherit_cache = False

    type = String()

    def __init__(
        self, column: SQLColumnExpression[Any], path: tuple[str | int, ...], separator: str
    ):
        super().__init__(column, path)
        self.separator = separator


@compiles(JsonJoin, "postgresql")
def _json_join_pg(element: JsonJoin, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    array = f"(CAST({column} AS jsonb) #> '{_postgres_path(element.path)}')"
    # Most lists (a hold's flags) are empty: answer those without a subquery.
    return (
        f"CASE WHEN jsonb_typeof({array}) <> 'array' THEN NULL "
        f"WHEN jsonb_array_length({array}) = 0 THEN '' "
        f"ELSE array_to_string(ARRAY(SELECT jsonb_array_elements_text({array})), "
        f"'{element.separator}') END"
    )


@compiles(JsonJoin, "sqlite")
def _json_join_sqlite(element: JsonJoin, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    path = _sqlite_path(element.path)
    return f"(SELECT group_concat(value, '{element.separator}') FROM json_each({column}, '{path}'))"


class JsonLength(_AtJsonPath):
    """The number of items of the JSON array at ``path`` (NULL if absent)."""

    inherit_cache = False

    type = Integer()


@compiles(JsonLength, "postgresql")
def _json_length_pg(element: JsonLength, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    return f"jsonb_array_length(CAST({column} AS jsonb) #> '{_postgres_path(element.path)}')"


@compiles(JsonLength, "sqlite")
def _json_length_sqlite(element: JsonLength, compiler: Any, **kw: Any) -> str:
    column = compiler.process(element.clauses, **kw)
    return f"json_array_length({column}, '{_sqlite_path(element.path)}')"


class DaysBetween(FunctionElement):
    """``later − earlier`` in days, rounded to a thousandth (about a minute and a half)."""

    type = Float()
    inherit_cache = True


@compiles(DaysBetween, "postgresql")
def _days_pg(element: DaysBetween, compiler: Any, **kw: Any) -> str:
    later, earlier = (compiler.process(c, **kw) for c in element.clauses)
    seconds = f"EXTRACT(EPOCH FROM ({later} - {earlier}))"
    return f"CAST(round({seconds} / {SECONDS_PER_DAY}, {DAYS_DECIMALS}) AS double precision)"


@compiles(DaysBetween, "sqlite")
def _days_sqlite(element: DaysBetween, compiler: Any, **kw: Any) -> str:
    later, earlier = (compiler.process(c, **kw) for c in element.clauses)
    return f"round(julianday({later}) - julianday({earlier}), {DAYS_DECIMALS})"


# Before every formula start at a cell boundary inside a text: an apostrophe. (A
# lookahead, so that a run of carriage returns, each boundary and start, is each seen;
# '-' first in its bracket, where both dialects read it as itself, not as a range.)
UNSAFE_PATTERN = (
    "(["
    + "".join(CELL_BOUNDARIES)
    + "])(?=[-"
    + "".join(c for c in FORMULA_STARTS if c != "-")
    + "])"
)
_UNSAFE = re.compile(UNSAFE_PATTERN)
REPLACEMENT = "\\1'"  # the boundary found, then the apostrophe
SQLITE_SAFE_TEXT = "chamberlab_safe_text"


def defuse(text: str | None) -> str | None:
    """``text`` with an apostrophe before each formula start that follows a cell boundary."""
    return None if text is None else _UNSAFE.sub(REPLACEMENT, text)


@event.listens_for(Pool, "connect")
def _register_sqlite_function(dbapi_connection: Any, _record: Any) -> None:
    # SQLite has no regular expressions of its own: it calls ``defuse``.
    if isinstance(dbapi_connection, sqlite3.Connection):
        dbapi_connection.create_function(SQLITE_SAFE_TEXT, 1, defuse, deterministic=True)


class DefusedBoundaries(FunctionElement):
    """The text with an apostrophe before each formula start after a cell boundary
    (``defuse``; a regular expression on PostgreSQL, the same one in Python on SQLite)."""

    type = String()
    inherit_cache = True


@compiles(DefusedBoundaries, "postgresql")
def _safe_text_pg(element: DefusedBoundaries, compiler: Any, **kw: Any) -> str:
    text = compiler.process(element.clauses, **kw)
    pattern = compiler.process(literal(UNSAFE_PATTERN), **kw)
    replacement = compiler.process(literal(REPLACEMENT), **kw)
    return f"regexp_replace({text}, {pattern}, {replacement}, 'g')"


@compiles(DefusedBoundaries, "sqlite")
def _safe_text_sqlite(element: DefusedBoundaries, compiler: Any, **kw: Any) -> str:
    return f"{SQLITE_SAFE_TEXT}({compiler.process(element.clauses, **kw)})"


def safe_text(expression: SQLColumnExpression[Any]) -> ColumnElement[Any]:
    """Text that a spreadsheet shows and never executes, whichever separator it splits on
    (German and French Excel split on ';'): an apostrophe before a formula start at the
    start of the text and after every cell boundary; nothing else changes."""
    defused = DefusedBoundaries(expression)
    return case(
        (func.substr(expression, 1, 1).in_(FORMULA_STARTS), literal("'") + defused),
        else_=defused,
    )


def boolean_text(expression: SQLColumnExpression[Any]) -> ColumnElement[Any]:
    """``true`` / ``false`` (empty when unknown), the same on every database."""
    return case((expression == literal(True), "true"), (expression == literal(False), "false"))
