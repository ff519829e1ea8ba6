"""The backup's manifest: what it holds and how to prove that nothing changed since."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

MANIFEST_NAME = "manifest.json"
FORMAT = "chamberlab-backup"
FORMAT_VERSION = 1


class BackupError(Exception):
    """A backup cannot be made or restored as asked; the message says why."""


@dataclass(frozen=True)
class Manifest:
    """The schema revision, the rows per table and the sha256 of every raw file by key."""

    alembic_revision: str
    created_at: str
    source_dialect: str
    tables: dict[str, int]
    raw_files: dict[str, str]
    format: str = FORMAT
    format_version: int = FORMAT_VERSION

    def write(self, directory: Path) -> None:
        text = json.dumps(asdict(self), indent=2, sort_keys=True)
        (directory / MANIFEST_NAME).write_text(text + "\n", encoding="utf-8")

    @classmethod
    def read(cls, directory: Path) -> Manifest:
        path = directory / MANIFEST_NAME
        try:
            values = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise BackupError(
                f"{directory} is not a chamberlab backup (no {MANIFEST_NAME})"
            ) from None
        except (OSError, ValueError) as error:
            raise BackupError(f"the manifest {path} cannot be read: {error}") from None
        if not isinstance(values, dict) or values.get("format") != FORMAT:
            raise BackupError(f"{path} is not a chamberlab backup manifest")
        if values.get("format_version") != FORMAT_VERSION:
            raise BackupError(
                f"backup format version {values.get('format_version')} is not supported "
                f"(this release reads version {FORMAT_VERSION})"
            )
        try:
            return cls(**values)
        except TypeError as error:
            raise BackupError(f"the manifest {path} is incomplete: {error}") from None
