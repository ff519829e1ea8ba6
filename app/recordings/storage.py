"""The raw-file store: uploaded recordings kept byte for byte on disk.

Each file is named by a fresh uuid (the uploader's filename is metadata only)
and its sha256 is kept beside the database row, so that a later read can prove
the bytes are the ones that were analysed. A file is written to a temporary
name, flushed to disk and then renamed, so that a crash never leaves a
half-written file under a real name. A disk that is full or read-only refuses
the upload with a message that says so, before any row names the file.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import DomainError

RAW_SUBDIR = "raw"
TEMP_SUFFIX = ".partial"
# Raw recordings are patient data: readable by the service's own user only.
FILE_MODE = 0o600
DIRECTORY_MODE = 0o700


class StoredFileError(Exception):
    """A stored raw file is missing or no longer matches its checksum."""


class StoreNotWritableError(DomainError, status_code=507, code="storage_unavailable"):
    """The disk under the data directory refuses new files (full, read-only, no permission)."""


# Why a write failed, in words an operator can act on; other errors stay unexpected.
UNWRITABLE_CAUSES = {
    errno.ENOSPC: "disk full",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
}


def unwritable_message(error: OSError) -> str | None:
    """The upload's refusal for a write that failed with ``error``, or None if not a disk fault."""
    cause = None if error.errno is None else UNWRITABLE_CAUSES.get(error.errno)
    if cause is None:
        return None
    return (
        f"the recordings store cannot be written: {cause}. Nothing was saved; "
        "try again later, and tell the administrator if it persists"
    )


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

    def save(self, data: bytes, *, sha256: str | None = None) -> StoredFile:
        """Write ``data`` durably under a new key and return where it went (``sha256``: the
        caller's digest of ``data``, when it has one already).

        A full or read-only disk raises StoreNotWritableError and leaves nothing behind.
        """
        key = str(uuid.uuid4())
        try:
            self._write_durably(self.path_for(key), data)
        except OSError as error:
            message = unwritable_message(error)
            if message is None:
                raise
            raise StoreNotWritableError(message) from error
        digest = sha256 or sha256_hex(data)
        return StoredFile(storage_key=key, sha256=digest, size_bytes=len(data))

    def put(self, storage_key: str, data: bytes) -> None:
        """Write ``data`` durably under an existing key (a restore); refuses to overwrite."""
        final = self.path_for(storage_key)
        if final.exists():
            raise FileExistsError(f"raw file {storage_key} already exists in the store")
        self._write_durably(final, data)

    def stored_keys(self) -> list[str]:
        """Every file the store holds (partial writes included), sorted."""
        return sorted(path.name for path in self.root.iterdir()) if self.root.is_dir() else []

    def _write_durably(self, final: Path, data: bytes) -> None:
        """Temporary name, fsync, rename, fsync of the directory: all or nothing on disk."""
        self.root.parent.mkdir(mode=DIRECTORY_MODE, parents=True, exist_ok=True)
        self.root.mkdir(mode=DIRECTORY_MODE, exist_ok=True)
        temp = final.with_name(final.name + TEMP_SUFFIX)
        try:
            descriptor = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, FILE_MODE)
            with os.fdopen(descriptor, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temp, final)
            _fsync_directory(self.root)
        except BaseException:
            # Cleaning up must not hide why the write failed (a read-only disk refuses it too).
            with contextlib.suppress(OSError):
                temp.unlink(missing_ok=True)
                final.unlink(missing_ok=True)
            raise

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
