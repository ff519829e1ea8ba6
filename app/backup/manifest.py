"""The backup's manifest: what it holds and how to prove that nothing changed since."""

from __future__ import annotations

import hashlib
import hmac
import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from app.backup.private_files import open_private

MANIFEST_NAME = "manifest.json"
FORMAT = "chamberlab-backup"
# 2: each table's sha256, the encryption's parameters and the manifest's signature.
FORMAT_VERSION = 2


class BackupError(Exception):
    """A backup cannot be made or restored as asked; the message says why."""


@dataclass(frozen=True)
class Manifest:
    """The schema revision, the rows and the sha256 of each table, the sha256 of every raw
    file by key, how the files are encrypted (None: not), and the HMAC of all of it under
    the audit key (``signature``), so that whoever edits a table cannot fix up its digest."""

    alembic_revision: str
    created_at: str
    source_dialect: str
    tables: dict[str, int]
    raw_files: dict[str, str]
    table_sha256: dict[str, str] = field(default_factory=dict)
    encryption: dict[str, str] | None = None
    signature: str = ""
    format: str = FORMAT
    format_version: int = FORMAT_VERSION

    def _signed_text(self) -> bytes:
        values: dict[str, Any] = asdict(self)
        values.pop("signature")
        return json.dumps(values, sort_keys=True, separators=(",", ":")).encode("utf-8")

    def signed(self, key: bytes) -> Manifest:
        digest = hmac.new(key, self._signed_text(), hashlib.sha256).hexdigest()
        return replace(self, signature=digest)

    def check_signature(self, key: bytes) -> None:
        if not hmac.compare_digest(self.signed(key).signature, self.signature):
            raise BackupError(
                "the backup's manifest does not match its signature: the manifest was changed, "
                "or the backup was made under another CHAMBERLAB_AUDIT_KEY"
            )

    def write(self, directory: Path) -> None:
        text = json.dumps(asdict(self), indent=2, sort_keys=True)
        with open_private(directory / MANIFEST_NAME) as handle:
            handle.write((text + "\n").encode("utf-8"))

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
