"""Making a backup of the database and raw files, and restoring one into an empty service.

The rows come from one consistent snapshot: on PostgreSQL a repeatable-read
read-only transaction, on SQLite a copy made with SQLite's online backup API.
The raw files are those the snapshot's recordings name, each checked against
the sha256 in its row and listed with it in the manifest, beside each table's
sha256; the manifest is signed with the audit key. A restore checks everything
first (the signature, schema revision, every table's and file's checksum, row
counts, the audit rows' hash chain, an empty target), then writes the files and
inserts all rows in one transaction, as the owner role; if that fails, the files
it wrote are removed again.
"""

from __future__ import annotations

import sqlite3
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

from sqlalchemy import (
    Connection,
    Integer,
    Table,
    create_engine,
    func,
    inspect,
    pool,
    select,
    text,
)
from sqlalchemy.engine import make_url

from app.audit.chain import audit_key, verify_rows
from app.backup.codec import Codec, Encrypted, EncryptionParameters, Plain
from app.backup.manifest import BackupError, Manifest
from app.backup.private_files import private_directory
from app.backup.rows import dump_table, load_table, read_table, table_digest
from app.core.config import Settings
from app.core.db import utcnow
from app.core.migrate import current_revisions, head_revision, runtime_role_of, upgrade_database
from app.recordings.storage import RAW_SUBDIR, RawFileStore, StoredFileError, sha256_hex
from app.tables import schema

ALEMBIC_TABLE = "alembic_version"


def tables() -> list[Table]:
    """Every table, parents before children."""
    return list(schema().sorted_tables)


def recordings_table() -> Table:
    return schema().tables["recording"]


@contextmanager
def snapshot(database_url: str) -> Iterator[Connection]:
    """A connection that sees one instant of the database for as long as it is open."""
    url = make_url(database_url)
    if url.get_backend_name() != "sqlite":
        engine = create_engine(database_url, poolclass=pool.NullPool)
        try:
            options = {"isolation_level": "REPEATABLE READ", "postgresql_readonly": True}
            with engine.connect().execution_options(**options) as connection, connection.begin():
                yield connection
        finally:
            engine.dispose()
        return
    if not url.database:
        raise BackupError(f"{database_url} names no database file to back up")
    with tempfile.TemporaryDirectory() as scratch:
        copy = Path(scratch) / "snapshot.db"
        with sqlite3.connect(url.database) as source, sqlite3.connect(copy) as target:
            source.backup(target)
        engine = create_engine(f"sqlite:///{copy}", poolclass=pool.NullPool)
        try:
            with engine.connect() as connection:
                yield connection
        finally:
            engine.dispose()


def refuse_unknown_tables(connection: Connection) -> None:
    """Every table the database holds must be one this backup knows, or its rows would be lost."""
    present = set(inspect(connection).get_table_names()) - {ALEMBIC_TABLE}
    unknown = present - {table.name for table in tables()}
    if unknown:
        raise BackupError(
            f"the database has tables this backup does not know: {', '.join(sorted(unknown))}; "
            "add their model module to app/tables.py"
        )


def refuse_unless_empty_directory(directory: Path, what: str) -> None:
    if directory.exists() and any(directory.iterdir()):
        raise BackupError(f"{what} {directory} is not empty; give a new or empty directory")


def backup_codec(settings: Settings, *, encrypt: bool) -> Codec:
    if not encrypt:
        return Plain()
    if settings.backup_key is None:
        raise BackupError("--encrypt needs the key in CHAMBERLAB_BACKUP_KEY")
    return Encrypted.new(settings.backup_key.get_secret_value())


def make_backup(settings: Settings, out: Path, *, encrypt: bool = False) -> Manifest:
    """Write a backup of the configured database and data directory into ``out``."""
    refuse_unless_empty_directory(out, "the backup directory")
    codec = backup_codec(settings, encrypt=encrypt)
    revision = head_revision(settings.database_url)
    if current_revisions(settings.database_url) != {revision}:
        raise BackupError(f"the database is not at revision {revision}: run `chamberlab migrate`")
    private_directory(out)
    store = RawFileStore(settings.data_dir)
    with snapshot(settings.database_url) as connection:
        refuse_unknown_tables(connection)
        dumped = {table.name: dump_table(connection, table, out, codec) for table in tables()}
        files = connection.execute(
            select(recordings_table().c.storage_key, recordings_table().c.sha256)
        ).all()
    checksums: dict[str, str] = {}
    for storage_key, sha256 in files:
        try:
            data = store.read(storage_key, sha256=sha256)
        except StoredFileError as error:
            raise BackupError(f"the backup would not be faithful: {error}") from None
        codec.write(out / RAW_SUBDIR / storage_key, raw_name(storage_key), iter([data]))
        checksums[storage_key] = sha256
    manifest = Manifest(
        alembic_revision=revision,
        created_at=utcnow().isoformat(),
        source_dialect=make_url(settings.database_url).get_backend_name(),
        tables={name: count for name, (count, _) in dumped.items()},
        raw_files=checksums,
        table_sha256={name: digest for name, (_, digest) in dumped.items()},
        encryption=asdict(codec.parameters) if isinstance(codec, Encrypted) else None,
    ).signed(audit_key(settings))
    manifest.write(out)
    return manifest


def raw_name(storage_key: str) -> str:
    """A raw file's name in the backup (what its encryption authenticates)."""
    return f"{RAW_SUBDIR}/{uuid.UUID(storage_key)}"


def check_backup(
    source: Path, manifest: Manifest, revision: str, codec: Codec, key: bytes
) -> dict[str, bytes]:
    """Everything about the backup that can be checked before writing; its raw files by key."""
    manifest.check_signature(key)
    if manifest.alembic_revision != revision:
        raise BackupError(
            f"the backup is of schema revision {manifest.alembic_revision}, this release is at "
            f"{revision}: restore it with the release that made it, then migrate"
        )
    known = {table.name for table in tables()}
    if set(manifest.tables) != known or set(manifest.table_sha256) != known:
        raise BackupError(f"the backup's tables {sorted(manifest.tables)} are not {sorted(known)}")
    for table in tables():
        if table_digest(table, source, codec) != manifest.table_sha256[table.name]:
            raise BackupError(
                f"table {table.name} in the backup was changed since it was made "
                "(its sha256 does not match the manifest's)"
            )
        rows = sum(1 for _ in read_table(table, source, codec))
        if rows != manifest.tables[table.name]:
            raise BackupError(
                f"table {table.name} has {rows} rows in the backup, the manifest says "
                f"{manifest.tables[table.name]}"
            )
    chain = verify_rows(read_table(audit_table(), source, codec), key)
    if not chain.intact:
        raise BackupError(
            f"the backup's audit trail is broken at row {chain.broken_at}: {chain.problem}"
        )
    recordings = read_table(recordings_table(), source, codec)
    named = {row["storage_key"]: row["sha256"] for row in recordings}
    if named != manifest.raw_files:
        raise BackupError("the recordings' checksums do not match the manifest's raw files")
    files: dict[str, bytes] = {}
    for storage_key, sha256 in manifest.raw_files.items():
        data = _read_copy(source, storage_key, codec)
        if sha256_hex(data) != sha256:
            raise BackupError(f"raw file {storage_key} in the backup does not match its sha256")
        files[storage_key] = data
    return files


def audit_table() -> Table:
    return schema().tables["audit_event"]


def _read_copy(source: Path, storage_key: str, codec: Codec) -> bytes:
    try:
        path = source / raw_name(storage_key)
        return b"".join(codec.read(path, raw_name(storage_key)))
    except FileNotFoundError:
        raise BackupError(f"raw file {storage_key} is missing from the backup") from None


def restore_codec(settings: Settings, manifest: Manifest) -> Codec:
    if manifest.encryption is None:
        return Plain()
    passphrase = None if settings.backup_key is None else settings.backup_key.get_secret_value()
    try:
        parameters = EncryptionParameters(**manifest.encryption)
    except TypeError as error:
        raise BackupError(f"the manifest's encryption is incomplete: {error}") from None
    return Encrypted.for_backup(passphrase, parameters)


def refuse_unless_empty_database(connection: Connection) -> None:
    for table in tables():
        if connection.scalar(select(func.count()).select_from(table)):
            raise BackupError(
                f"the target database is not empty (table {table.name} has rows); "
                "restore only into a new database"
            )


def restore_backup(settings: Settings, source: Path) -> Manifest:
    """Restore the backup in ``source`` into the configured (empty) database and data directory."""
    manifest = Manifest.read(source)
    # As the owner role: it builds the schema and sets the id sequences.
    database_url = settings.migration_url
    revision = head_revision(database_url)
    codec = restore_codec(settings, manifest)
    files = check_backup(source, manifest, revision, codec, audit_key(settings))
    store = RawFileStore(settings.data_dir)
    refuse_unless_empty_directory(store.root, "the raw-file store")
    current = current_revisions(database_url)
    if current and current != {revision}:
        raise BackupError(f"the target database is at revision {', '.join(sorted(current))}")
    if not current:
        runtime_role = runtime_role_of(settings.database_url)
        upgrade_database(database_url, revision, runtime_role=runtime_role)
    engine = create_engine(database_url, poolclass=pool.NullPool)
    try:
        with engine.begin() as connection:
            refuse_unless_empty_database(connection)
            written = _write_files(store, files)
            try:
                for table in tables():
                    load_table(connection, table, source, codec)
                _reset_sequences(connection)
            except BaseException:
                for storage_key in written:
                    store.delete(storage_key)
                raise
    finally:
        engine.dispose()
    return manifest


def _write_files(store: RawFileStore, files: dict[str, bytes]) -> list[str]:
    written: list[str] = []
    try:
        for storage_key, data in files.items():
            store.put(storage_key, data)
            written.append(storage_key)
    except BaseException:
        for storage_key in written:
            store.delete(storage_key)
        raise
    return written


def _reset_sequences(connection: Connection) -> None:
    """After inserting explicit ids, PostgreSQL's id sequences must continue past them."""
    if connection.dialect.name != "postgresql":
        return
    for table in tables():
        if "id" not in table.c or not isinstance(table.c.id.type, Integer):
            continue
        connection.execute(
            text(
                f"SELECT setval(pg_get_serial_sequence('{table.name}', 'id'), "
                f"coalesce(max(id), 1), max(id) IS NOT NULL) FROM {table.name}"
            )
        )
