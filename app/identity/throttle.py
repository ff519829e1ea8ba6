"""Throttling failed log-ins with exponential back-off, without locking anyone out.

Failures are counted under two keys: the source address, and the source address with the
e-mail typed. After a failure a key is blocked for 1, 2, 4 … s (up to
``login_backoff_max_s``); the address key only once it has more failures than
``login_address_free_failures``, so that the typing mistakes of a clinic behind one address
do not hold up each other. No key names an account alone: failures from elsewhere never
keep its owner out. The e-mail need not belong to an account, so known and unknown
addresses are throttled alike. A key's count is forgotten once it has been quiet for
``FORGET_AFTER``, and the address-and-e-mail key at a successful log-in.

Keys are stored as keyed hashes (never what was typed; installations sharing one Redis
under different secrets keep apart), in Redis where the service has one
(every server process sees the same counts) and in the database otherwise.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import math
from dataclasses import dataclass
from datetime import datetime, timedelta
from functools import lru_cache
from typing import Protocol

import redis
from sqlalchemy import case, delete, select
from sqlalchemy.dialects.postgresql import insert as postgres_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import utcnow
from app.identity.models import LoginThrottle

FORGET_AFTER = timedelta(hours=1)

logger = logging.getLogger("chamberlab.login")
REDIS_PREFIX = "chamberlab:login-throttle:"


@dataclass(frozen=True)
class ThrottleKey:
    digest: str
    free_failures: int


def backoff_s(failures: int, free_failures: int, cap_s: int) -> float:
    """Seconds a key stays blocked after its ``failures``-th failure: 0, then 1, 2, 4 …"""
    over = failures - free_failures
    return 0.0 if over <= 0 else float(min(cap_s, 2 ** min(over - 1, 62)))


def normalised_email(email: str) -> str:
    return email.strip().lower()[:254]


def login_keys(*, address: str, email: str, settings: Settings) -> tuple[ThrottleKey, ...]:
    secret = settings.secret_key.get_secret_value().encode()

    def digest(label: str) -> str:
        return hmac.new(secret, f"login-throttle:{label}".encode(), hashlib.sha256).hexdigest()

    return (
        ThrottleKey(digest(f"address:{address}"), settings.login_address_free_failures),
        ThrottleKey(digest(f"pair:{address}\n{normalised_email(email)}"), 0),
    )


class ThrottleStore(Protocol):
    def wait_s(self, keys: tuple[ThrottleKey, ...]) -> float:
        """Seconds until every key is free again (0 when none is blocked)."""
        ...

    def failed(self, keys: tuple[ThrottleKey, ...]) -> None: ...

    def forget(self, key: ThrottleKey) -> None: ...


class DatabaseStore:
    """The counts in the ``login_throttle`` table, in the caller's transaction."""

    def __init__(self, session: Session, cap_s: int) -> None:
        self.session = session
        self.cap_s = cap_s

    def wait_s(self, keys: tuple[ThrottleKey, ...]) -> float:
        now = utcnow()
        blocked = self.session.scalars(
            select(LoginThrottle.blocked_until).where(
                LoginThrottle.key.in_([key.digest for key in keys]),
                LoginThrottle.blocked_until > now,
            )
        ).all()
        return max(((until - now).total_seconds() for until in blocked), default=0.0)

    def _count(self, key: ThrottleKey, now: datetime) -> int:
        # One statement, so that concurrent failures cannot overwrite each other's count;
        # a count that went quiet for FORGET_AFTER starts again at one.
        dialect = self.session.get_bind().dialect.name
        insert = postgres_insert if dialect == "postgresql" else sqlite_insert
        stale = LoginThrottle.last_failure_at < now - FORGET_AFTER
        statement = (
            insert(LoginThrottle)
            .values(key=key.digest, failures=1, last_failure_at=now, blocked_until=now)
            .on_conflict_do_update(
                index_elements=[LoginThrottle.key],
                set_={
                    "failures": case((stale, 1), else_=LoginThrottle.failures + 1),
                    "last_failure_at": now,
                },
            )
            .returning(LoginThrottle.failures)
        )
        return int(self.session.execute(statement).scalar_one())

    def failed(self, keys: tuple[ThrottleKey, ...]) -> None:
        now = utcnow()
        for key in keys:
            failures = self._count(key, now)
            wait = backoff_s(failures, key.free_failures, self.cap_s)
            if wait > 0:
                row = self.session.get(LoginThrottle, key.digest, populate_existing=True)
                if row is not None:
                    row.blocked_until = now + timedelta(seconds=wait)
        self.session.execute(
            delete(LoginThrottle).where(LoginThrottle.last_failure_at < now - FORGET_AFTER)
        )

    def forget(self, key: ThrottleKey) -> None:
        self.session.execute(delete(LoginThrottle).where(LoginThrottle.key == key.digest))


@lru_cache(maxsize=4)
def _redis(url: str) -> redis.Redis:
    return redis.Redis.from_url(url, socket_timeout=5, socket_connect_timeout=5)


class RedisStore:
    """The counts in Redis: ``…:n:<key>`` counts failures, ``…:block:<key>`` lives as long as
    the block (both expire by themselves). While Redis cannot be reached the database
    counts instead (``fallback``): log-ins go on, and stay throttled."""

    def __init__(self, url: str, cap_s: int, fallback: ThrottleStore) -> None:
        self.client = _redis(url)
        self.prefix = REDIS_PREFIX
        self.cap_s = cap_s
        self.fallback = fallback

    def wait_s(self, keys: tuple[ThrottleKey, ...]) -> float:
        try:
            return max(self._wait_s(keys), self.fallback.wait_s(keys))
        except redis.RedisError as error:
            logger.warning("login throttle: Redis unavailable (%s); using the database", error)
            return self.fallback.wait_s(keys)

    def failed(self, keys: tuple[ThrottleKey, ...]) -> None:
        try:
            self._failed(keys)
        except redis.RedisError as error:
            logger.warning("login throttle: Redis unavailable (%s); using the database", error)
            self.fallback.failed(keys)

    def forget(self, key: ThrottleKey) -> None:
        try:
            self.client.delete(f"{self.prefix}n:{key.digest}", f"{self.prefix}block:{key.digest}")
        except redis.RedisError as error:
            logger.warning("login throttle: Redis unavailable (%s)", error)
        self.fallback.forget(key)

    def _wait_s(self, keys: tuple[ThrottleKey, ...]) -> float:
        pipe = self.client.pipeline(transaction=False)
        for key in keys:
            pipe.pttl(f"{self.prefix}block:{key.digest}")
        remaining = [int(ms) for ms in pipe.execute()]
        return max((ms / 1000 for ms in remaining if ms > 0), default=0.0)

    def _failed(self, keys: tuple[ThrottleKey, ...]) -> None:
        forget_s = int(FORGET_AFTER.total_seconds())
        for key in keys:
            count_key = f"{self.prefix}n:{key.digest}"
            pipe = self.client.pipeline(transaction=True)
            pipe.incr(count_key)
            pipe.expire(count_key, forget_s)
            failures = int(pipe.execute()[0])
            wait = backoff_s(failures, key.free_failures, self.cap_s)
            if wait > 0:
                block_key = f"{self.prefix}block:{key.digest}"
                self.client.set(block_key, 1, px=math.ceil(wait * 1000))


def throttle_store(session: Session, settings: Settings) -> ThrottleStore:
    database = DatabaseStore(session, settings.login_backoff_max_s)
    if settings.redis_url is not None:
        return RedisStore(settings.redis_url, settings.login_backoff_max_s, fallback=database)
    return database
