"""Password hashing (argon2) and opaque session tokens, stored only as hashes."""

from __future__ import annotations

import hashlib
import hmac
import secrets
from functools import lru_cache

from pwdlib import PasswordHash
from pwdlib.hashers.argon2 import Argon2Hasher

TOKEN_BYTES = 32
MIN_PASSWORD_LENGTH = 12  # NIST SP 800-63B asks for 8 at least; 12 leaves room for words
# OWASP's recommended argon2id parameters: 19 MiB, two passes, one lane.
ARGON2_MEMORY_KIB = 19 * 1024
ARGON2_TIME_COST = 2
ARGON2_PARALLELISM = 1


@lru_cache(maxsize=1)
def _password_hasher() -> PasswordHash:
    hasher = Argon2Hasher(
        time_cost=ARGON2_TIME_COST, memory_cost=ARGON2_MEMORY_KIB, parallelism=ARGON2_PARALLELISM
    )
    return PasswordHash((hasher,))


def hash_password(password: str) -> str:
    return _password_hasher().hash(password)


def verify_password(password: str, password_hash: str) -> bool:
    return _password_hasher().verify(password, password_hash)


@lru_cache(maxsize=1)
def _decoy_hash() -> str:
    return hash_password(secrets.token_urlsafe(16))


def burn_password_check(password: str) -> None:
    """Spend the time of one verification, so that unknown e-mails answer as slowly as known."""
    verify_password(password, _decoy_hash())


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def token_digest(token: str, secret_key: str) -> str:
    """What the database keeps of a session token: its HMAC-SHA-256, never the token itself.

    Keying the hash with the service's secret means a copy of the database
    alone cannot be used to check guessed tokens, and changing the secret ends
    every session at once.
    """
    return hmac.new(secret_key.encode("utf-8"), token.encode("utf-8"), hashlib.sha256).hexdigest()
