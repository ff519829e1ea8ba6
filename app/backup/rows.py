"""Table rows as JSON lines and back, typed by the schema rather than guessed.

A logical dump (not pg_dump) so that one format serves SQLite and PostgreSQL
alike: an embedded installation can be restored onto PostgreSQL, no server
binaries of a matching version are needed, and every row is read back
through the same column types that wrote it. Dates and timestamps are ISO
8601 text (timestamps always with their UTC offset); everything else is
already JSON. A JSON column keeps the difference between SQL NULL (the key is
left out of the line) and a stored JSON ``null`` (the key is there, None).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from datetime import date, datetime
from itertools import groupby
from pathlib import Path
from typing import Any

from sqlalchemy import JSON, Connection, Date, DateTime, Table, select

from app.backup.codec import Codec
from app.backup.manifest import BackupError

TABLES_DIR = "tables"
INSERT_CHUNK = 500
SQL_NULL_SUFFIX = "__is_sql_null"


def table_name(table: Table) -> str:
    """The table's file, relative to the backup directory."""
    return f"{TABLES_DIR}/{table.name}.jsonl"


def table_path(directory: Path, table: Table) -> Path:
    return directory / table_name(table)


def _temporal_kind(table: Table, name: str) -> type[datetime] | type[date] | None:
    column_type = table.c[name].type
    if isinstance(column_type, DateTime) or isinstance(
        getattr(column_type, "impl", None), DateTime
    ):
        return datetime
    if isinstance(column_type, Date):
        return date
    return None


def json_columns(table: Table) -> list[str]:
    return [column.name for column in table.columns if isinstance(column.type, JSON)]


def encode_row(row: dict[str, Any]) -> str:
    """One line; a JSON column that is SQL NULL (flagged by its ``__is_sql_null``) is left out."""
    sql_nulls = {
        name.removesuffix(SQL_NULL_SUFFIX)
        for name, flag in row.items()
        if name.endswith(SQL_NULL_SUFFIX) and flag
    }
    values = {
        name: value.isoformat() if isinstance(value, date | datetime) else value
        for name, value in row.items()
        if not name.endswith(SQL_NULL_SUFFIX) and name not in sql_nulls
    }
    return json.dumps(values, sort_keys=True, allow_nan=True)


def decode_row(table: Table, line: str) -> dict[str, Any]:
    values = json.loads(line)
    unknown = set(values) - set(table.c.keys())
    if unknown:
        raise BackupError(f"table {table.name} in the backup has unknown columns {sorted(unknown)}")
    for name, value in values.items():
        kind = _temporal_kind(table, name)
        if value is not None and kind is not None:
            values[name] = kind.fromisoformat(value)
    return values


def dump_table(
    connection: Connection, table: Table, directory: Path, codec: Codec
) -> tuple[int, str]:
    """Write every row of ``table`` (in primary-key order); how many, and the sha256 of the
    rows file as written before any encryption."""
    digest = hashlib.sha256()
    count = 0

    def lines() -> Iterator[bytes]:
        nonlocal count
        flags = [
            table.c[name].is_(None).label(name + SQL_NULL_SUFFIX) for name in json_columns(table)
        ]
        query = select(table, *flags).order_by(*table.primary_key.columns)
        for row in connection.execute(query).mappings():
            line = (encode_row(dict(row)) + "\n").encode("utf-8")
            digest.update(line)
            count += 1
            yield line

    codec.write(table_path(directory, table), table_name(table), lines())
    return count, digest.hexdigest()


def table_digest(table: Table, directory: Path, codec: Codec) -> str:
    """The sha256 of the table's rows file as the backup holds it (decrypted)."""
    digest = hashlib.sha256()
    for chunk in _chunks(table, directory, codec):
        digest.update(chunk)
    return digest.hexdigest()


def _chunks(table: Table, directory: Path, codec: Codec) -> Iterator[bytes]:
    try:
        yield from codec.read(table_path(directory, table), table_name(table))
    except FileNotFoundError:
        raise BackupError(f"the backup has no rows file for table {table.name}") from None


def read_table(table: Table, directory: Path, codec: Codec) -> Iterator[dict[str, Any]]:
    path = table_path(directory, table)
    pending = b""
    number = 0
    for chunk in _chunks(table, directory, codec):
        pending += chunk
        *complete, pending = pending.split(b"\n")
        for line in complete:
            number += 1
            yield _decoded(table, path, number, line)
    if pending:
        yield _decoded(table, path, number + 1, pending)


def _decoded(table: Table, path: Path, number: int, line: bytes) -> dict[str, Any]:
    try:
        return decode_row(table, line.decode("utf-8"))
    except ValueError as error:
        raise BackupError(f"{path} line {number} is not a valid row: {error}") from None


def load_table(connection: Connection, table: Table, directory: Path, codec: Codec) -> int:
    """Insert the backup's rows of ``table``; how many.

    Consecutive rows with the same columns go in one statement; a row that
    leaves a column out gets SQL NULL there, as it had.
    """
    count = 0
    for _, same_columns in groupby(
        read_table(table, directory, codec), key=lambda row: sorted(row)
    ):
        batch = list(same_columns)
        for start in range(0, len(batch), INSERT_CHUNK):
            connection.execute(table.insert(), batch[start : start + INSERT_CHUNK])
        count += len(batch)
    return count
