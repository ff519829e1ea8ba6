"""``chamberlab backup --out DIR`` and ``chamberlab restore --from DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.backup.manifest import BackupError

USER_ERRORS: tuple[type[Exception], ...] = (BackupError,)


def register(subparsers: argparse._SubParsersAction) -> None:
    backup = subparsers.add_parser(
        "backup",
        help="write the database and every raw file, with checksums, into a new directory",
        description="Back up the configured database (one consistent snapshot) and the raw "
        "files its recordings name, with a manifest of the schema revision and checksums.",
    )
    backup.add_argument("--out", type=Path, required=True, help="a new or empty directory")
    backup.add_argument(
        "--encrypt",
        action="store_true",
        help="encrypt every table and raw file with the key in CHAMBERLAB_BACKUP_KEY "
        "(AES-256-GCM, key derived by scrypt); restore then needs the same key",
    )
    backup.set_defaults(handler=backup_command)

    restore = subparsers.add_parser(
        "restore",
        help="restore a backup into an empty database and an empty data directory",
        description="Check a backup (manifest, schema revision, checksums) and restore it into "
        "the configured database and data directory, both of which must be empty.",
    )
    restore.add_argument(
        "--from", dest="source", type=Path, required=True, help="a backup directory"
    )
    restore.set_defaults(handler=restore_command)


def backup_command(args: argparse.Namespace) -> int:
    from app.backup.service import make_backup
    from app.core.config import get_settings

    try:
        manifest = make_backup(get_settings(), args.out, encrypt=args.encrypt)
    except OSError as error:  # a disk that cannot be read or written is the operator's to fix
        raise BackupError(f"the backup could not be written: {error}") from error
    rows = sum(manifest.tables.values())
    print(
        f"backup written to {args.out}: {rows} rows in {len(manifest.tables)} tables, "
        f"{len(manifest.raw_files)} raw files, schema revision {manifest.alembic_revision}"
        + (", encrypted" if manifest.encryption else "")
    )
    return 0


def restore_command(args: argparse.Namespace) -> int:
    from app.backup.service import restore_backup
    from app.core.config import get_settings

    try:
        manifest = restore_backup(get_settings(), args.source)
    except OSError as error:
        raise BackupError(f"the backup could not be restored: {error}") from error
    rows = sum(manifest.tables.values())
    print(
        f"restored {rows} rows and {len(manifest.raw_files)} raw files from {args.source} "
        f"(schema revision {manifest.alembic_revision}, made {manifest.created_at})"
    )
    return 0
