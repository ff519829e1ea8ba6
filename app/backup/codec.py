"""How a backup's files are written and read back: as they are, or encrypted.

``chamberlab backup --encrypt`` encrypts every table and raw file with AES-256-GCM
(``cryptography``) under a key derived from ``CHAMBERLAB_BACKUP_KEY`` by scrypt (n=2**15,
r=8, p=1, a random 16-byte salt per backup, kept in the manifest). A file is a series of
1 MiB chunks, each with its own nonce (a random per-file prefix and the chunk's number)
and authenticated together with the file's name, its number and whether it is the last:
chunks cannot be changed, swapped between files, reordered or cut off unnoticed. The
manifest keeps a check value of the key, so that a wrong key is named as such.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Protocol

from cryptography.exceptions import InvalidTag
from cryptography.hazmat.primitives.ciphers.aead import AESGCM
from cryptography.hazmat.primitives.kdf.scrypt import Scrypt

from app.backup.manifest import BackupError
from app.backup.private_files import open_private

CHUNK_BYTES = 1 << 20
SCHEME = "AES-256-GCM, 1 MiB chunks"
KDF = "scrypt n=32768 r=8 p=1"
SCRYPT_N, SCRYPT_R, SCRYPT_P = 2**15, 8, 1
MAGIC = b"CLBK1"
PREFIX_BYTES = 8
_LENGTH = struct.Struct(">I")


class Codec(Protocol):
    def write(self, path: Path, name: str, chunks: Iterator[bytes]) -> None: ...

    def read(self, path: Path, name: str) -> Iterator[bytes]: ...


class Plain:
    """Files as they are."""

    def write(self, path: Path, name: str, chunks: Iterator[bytes]) -> None:
        with open_private(path) as handle:
            for chunk in chunks:
                handle.write(chunk)

    def read(self, path: Path, name: str) -> Iterator[bytes]:
        with open(path, "rb") as handle:
            while chunk := handle.read(CHUNK_BYTES):
                yield chunk


@dataclass(frozen=True)
class EncryptionParameters:
    """What the manifest records of the encryption (never the key)."""

    scheme: str
    kdf: str
    salt: str
    key_check: str


def _derive(passphrase: str, salt: bytes) -> bytes:
    scrypt = Scrypt(salt=salt, length=32, n=SCRYPT_N, r=SCRYPT_R, p=SCRYPT_P)
    return scrypt.derive(passphrase.encode("utf-8"))


def _key_check(key: bytes) -> str:
    return hmac.new(key, b"chamberlab backup key check", hashlib.sha256).hexdigest()


def _associated(name: str, number: int, last: bool) -> bytes:
    return name.encode("utf-8") + b"\0" + struct.pack(">I?", number, last)


class Encrypted:
    """AES-256-GCM in authenticated chunks (see the module's docstring)."""

    def __init__(self, key: bytes, parameters: EncryptionParameters) -> None:
        self._aead = AESGCM(key)
        self.parameters = parameters

    @classmethod
    def new(cls, passphrase: str) -> Encrypted:
        salt = secrets.token_bytes(16)
        key = _derive(passphrase, salt)
        return cls(key, EncryptionParameters(SCHEME, KDF, salt.hex(), _key_check(key)))

    @classmethod
    def for_backup(cls, passphrase: str | None, parameters: EncryptionParameters) -> Encrypted:
        if parameters.scheme != SCHEME or parameters.kdf != KDF:
            raise BackupError(f"the backup's encryption ({parameters.scheme}) is not supported")
        if not passphrase:
            raise BackupError("the backup is encrypted: set CHAMBERLAB_BACKUP_KEY to its key")
        key = _derive(passphrase, bytes.fromhex(parameters.salt))
        if not hmac.compare_digest(_key_check(key), parameters.key_check):
            raise BackupError("CHAMBERLAB_BACKUP_KEY is not the key this backup was encrypted with")
        return cls(key, parameters)

    def write(self, path: Path, name: str, chunks: Iterator[bytes]) -> None:
        prefix = secrets.token_bytes(PREFIX_BYTES)
        with open_private(path) as handle:
            handle.write(MAGIC + prefix)
            number, pending = 0, b""
            for chunk in chunks:
                pending += chunk
                while len(pending) > CHUNK_BYTES:
                    self._frame(handle, prefix, name, number, pending[:CHUNK_BYTES], last=False)
                    pending, number = pending[CHUNK_BYTES:], number + 1
            self._frame(handle, prefix, name, number, pending, last=True)

    def _frame(
        self, handle: BinaryIO, prefix: bytes, name: str, number: int, data: bytes, *, last: bool
    ) -> None:
        nonce = prefix + struct.pack(">I", number)
        sealed = self._aead.encrypt(nonce, data, _associated(name, number, last))
        handle.write(_LENGTH.pack(len(sealed)) + sealed)

    def read(self, path: Path, name: str) -> Iterator[bytes]:
        with open(path, "rb") as handle:
            head = handle.read(len(MAGIC) + PREFIX_BYTES)
            if not head.startswith(MAGIC):
                raise BackupError(f"{name} in the backup is not an encrypted backup file")
            prefix = head[len(MAGIC) :]
            frame = self._next(handle, name)
            number = 0
            while frame is not None:
                following = self._next(handle, name)
                nonce = prefix + struct.pack(">I", number)
                associated = _associated(name, number, following is None)
                try:
                    yield self._aead.decrypt(nonce, frame, associated)
                except InvalidTag:
                    raise BackupError(
                        f"{name} in the backup was changed, cut short or moved (chunk {number} "
                        "does not authenticate)"
                    ) from None
                frame, number = following, number + 1

    @staticmethod
    def _next(handle: BinaryIO, name: str) -> bytes | None:
        length = handle.read(_LENGTH.size)
        if not length:
            return None
        (size,) = _LENGTH.unpack(length) if len(length) == _LENGTH.size else (-1,)
        frame = handle.read(size) if size > 0 else b""
        if size <= 0 or len(frame) != size:
            raise BackupError(f"{name} in the backup is cut short")
        return frame
