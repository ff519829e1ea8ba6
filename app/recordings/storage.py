"""The raw-file store: uploaded recordings kept byte for byte on disk.

Each file is named by a fresh uuid (the uploader's filename is metadata only)
and its sha256 is kept beside the database row, so that a later read can prove
the bytes are the ones that were analysed. A file is written to a temporary
name, flushed to disk and then renamed, so that a crash never leaves a
half-written file under a real name.
"""

from __future__ import annotations

import hashlib
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

RAW_SUBDIR = "raw"
TEMP_SUFFIX = ".partial"


class StoredFileError(Exception):
    """A stored raw file is missing or no longer matches its checksum."""


@dataclass(frozen=True)
class StoredFile:
    """Where a raw file lives in the store and what its bytes hash to."""

    storage_key: str
    sha256: str
    size_bytes: int


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class RawFileStore:
    """Raw uploads under ``<data_dir>/raw/<uuid>``."""

    def __init__(self, data_dir: Path) -> None:
        self.root = Path(data_dir) / RAW_SUBDIR

    def path_for(self, storage_key: str) -> Path:
        # Keys are uuids we generated; anything else is refused so that a row
        # can never point outside the store.
        return self.root / str(uuid.UUID(storage_key))

    def save(self, data: bytes) -> StoredFile:
        """Write ``data`` durably under a new key and return where it went."""
        self.root.mkdir(parents=True, exist_ok=True)
        key = str(uuid.uuid4())
        final = self.path_for(key)
        temp = final.with_name(final.name + TEMP_SUFFIX)
        try:
            with open(temp, "xb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temp, final)
        except BaseException:
            temp.unlink(missing_ok=True)
            raise
        _fsync_directory(self.root)
        return StoredFile(storage_key=key, sha256=sha256_hex(data), size_bytes=len(data))

    def read(self, storage_key: str, *, sha256: str) -> bytes:
        """The stored bytes, checked against the checksum recorded at upload."""
        try:
            data = self.path_for(storage_key).read_bytes()
        except FileNotFoundError as error:
            raise StoredFileError(f"raw file {storage_key} is missing from the store") from error
        if sha256_hex(data) != sha256:
            raise StoredFileError(f"raw file {storage_key} does not match its sha256")
        return data

    def delete(self, storage_key: str) -> None:
        self.path_for(storage_key).unlink(missing_ok=True)

    def remove_unreferenced(self, referenced: set[str], *, older_than_s: float) -> int:
        """Delete files (and abandoned partial writes) that no row names; return how many.

        Only files older than ``older_than_s`` go: a file is written before its
        row commits, so a fresh file without a row may be an upload in progress.
        """
        if not self.root.is_dir():
            return 0
        cutoff = time.time() - older_than_s
        removed = 0
        for path in self.root.iterdir():
            key = path.name.removesuffix(TEMP_SUFFIX)
            if (key not in referenced or path.name != key) and path.stat().st_mtime < cutoff:
                path.unlink(missing_ok=True)
                removed += 1
        return removed


def _fsync_directory(directory: Path) -> None:
    """Make the rename itself durable (POSIX: the directory entry must be flushed)."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
