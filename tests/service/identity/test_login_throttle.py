"""Failed log-ins back off per address and per address and e-mail, alike for known and
unknown e-mails, never lock an account out, and are counted where every server process
sees them (the database in the embedded mode, Redis in production)."""

from __future__ import annotations

from collections.abc import Callable
from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select, update

from app.audit.models import AuditEvent
from app.core.db import session_factory, utcnow
from app.identity.models import LoginThrottle
from app.identity.roles import Role
from app.identity.throttle import backoff_s
from tests.service.accounts import TEST_PASSWORD, add_user, unique_email
from tests.support.services import ensure_redis, redis_url, require

LOGIN = "/api/v1/auth/login"


def attempt(client: TestClient, email: str, password: str):
    return client.post(LOGIN, json={"email": email, "password": password})


def from_address(client: TestClient, address: str) -> TestClient:
    """Another client of the same app, calling from ``address``."""
    return TestClient(client.app, client=(address, 50000))


def unblock(database_url: str) -> None:
    """Let every block of the database store run out (instead of waiting for it)."""
    with session_factory(database_url)() as session:
        session.execute(update(LoginThrottle).values(blocked_until=utcnow()))
        session.commit()


def block_lengths_s(database_url: str) -> list[float]:
    """How long each blocked key of the database store was blocked at its last failure."""
    with session_factory(database_url)() as session:
        rows = session.execute(select(LoginThrottle.last_failure_at, LoginThrottle.blocked_until))
        lengths = [(until - last).total_seconds() for last, until in rows]
    return sorted(length for length in lengths if length > 0)


def stored_keys(database_url: str) -> set[str]:
    with session_factory(database_url)() as session:
        return set(session.scalars(select(LoginThrottle.key)))


def prolong_blocks(database_url: str) -> None:
    """Make the current blocks last a minute, so that a slow machine's next request still
    meets them."""
    with session_factory(database_url)() as session:
        session.execute(
            update(LoginThrottle)
            .where(LoginThrottle.blocked_until > LoginThrottle.last_failure_at)
            .values(blocked_until=utcnow() + timedelta(seconds=59.5))
        )
        session.commit()


def test_the_back_off_doubles_from_one_second_up_to_the_cap() -> None:
    assert [backoff_s(n, 0, 300) for n in range(1, 12)] == [
        1,
        2,
        4,
        8,
        16,
        32,
        64,
        128,
        256,
        300,
        300,
    ]
    assert [backoff_s(n, 3, 60) for n in range(1, 6)] == [0, 0, 0, 1, 2]
    assert backoff_s(10_000, 0, 60) == 60


def test_a_failure_blocks_the_next_attempt_of_that_email_from_that_address(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url)
    assert attempt(client, user.email, "not the password").status_code == 401
    assert block_lengths_s(sqlite_url) == [1.0]
    prolong_blocks(sqlite_url)
    blocked = attempt(client, user.email, TEST_PASSWORD)  # even the right password waits
    assert blocked.status_code == 429
    assert blocked.headers["retry-after"] == "60"
    assert blocked.json() == {
        "code": "too_many_attempts",
        "detail": "too many failed log-ins; try again in 60 s",
    }
    unblock(sqlite_url)
    assert attempt(client, user.email, "wrong again").status_code == 401
    assert block_lengths_s(sqlite_url) == [2.0]
    unblock(sqlite_url)
    assert attempt(client, user.email, TEST_PASSWORD).status_code == 200
    # A success starts the address-and-e-mail count afresh: one failure, one second again.
    assert attempt(client, user.email, "a slip").status_code == 401
    assert block_lengths_s(sqlite_url) == [1.0]


def test_known_and_unknown_emails_answer_alike(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url)
    answers: dict[str, list[tuple]] = {}
    for name, address, email in (
        ("known", "192.0.2.1", user.email),
        ("unknown", "192.0.2.2", unique_email("nobody")),
    ):
        caller = from_address(client, address)
        answers[name] = []
        for _ in range(3):
            failed = attempt(caller, email, "guess")
            prolong_blocks(sqlite_url)
            refused = attempt(caller, email, "guess")
            unblock(sqlite_url)
            for answer in (failed, refused):
                answers[name].append(
                    (answer.status_code, answer.json(), answer.headers.get("retry-after"))
                )
    assert [status for status, _, _ in answers["known"]] == [401, 429] * 3
    assert answers["known"] == answers["unknown"]


def test_failures_from_elsewhere_never_lock_the_owner_out(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url)
    for number in range(30):
        attacker = from_address(client, f"198.51.100.{number}")
        assert attempt(attacker, user.email, f"guess {number}").status_code == 401
    owner = from_address(client, "203.0.113.7")
    assert attempt(owner, user.email, TEST_PASSWORD).status_code == 200


def test_a_spray_from_one_address_is_refused_after_its_free_failures(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url, login_address_free_failures=5)
    statuses = [
        attempt(client, unique_email(f"spray{n}"), "Summer2026!").status_code for n in range(40)
    ]
    assert statuses[:5] == [401] * 5
    assert statuses[5] == 401  # the sixth failure is the first that blocks
    assert set(statuses[6:]) == {429}
    # The sprayed address cannot log in meanwhile either, any account; others can.
    assert attempt(client, user.email, TEST_PASSWORD).status_code == 429
    assert (
        attempt(from_address(client, "203.0.113.9"), user.email, TEST_PASSWORD).status_code == 200
    )
    # Refused attempts are not audited one by one (a spray must not fill the log).
    with session_factory(sqlite_url)() as session:
        failed = session.scalars(
            select(AuditEvent).where(AuditEvent.action == "login_failed")
        ).all()
    assert len(failed) == 6


def test_the_counts_are_shared_by_server_processes_on_the_database(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.THERAPIST,))
    first = from_address(make_client(postgres_url), "172.16.0.1")
    second = from_address(make_client(postgres_url), "172.16.0.1")  # another app, one database
    assert attempt(first, user.email, "wrong").status_code == 401
    prolong_blocks(postgres_url)
    assert attempt(second, user.email, TEST_PASSWORD).status_code == 429
    with session_factory(postgres_url)() as session:
        stored = session.scalars(select(LoginThrottle.key)).all()
    # Keyed hashes only: neither the e-mail nor the address is stored.
    assert stored and not [key for key in stored if "@" in key or "172.16" in key]
    unblock(postgres_url)
    assert attempt(second, user.email, TEST_PASSWORD).status_code == 200


def test_the_counts_are_shared_by_server_processes_through_redis(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    require(ensure_redis(), "Redis")
    import redis

    url = redis_url(3)
    store = redis.Redis.from_url(url)
    store.flushdb()
    user = add_user(postgres_url, (Role.THERAPIST,))
    first = from_address(make_client(postgres_url, redis_url=url), "172.16.0.2")
    second = from_address(make_client(postgres_url, redis_url=url), "172.16.0.2")
    in_database = stored_keys(postgres_url)
    assert attempt(first, user.email, "wrong").status_code == 401
    assert stored_keys(postgres_url) == in_database  # counted in Redis, not the database
    blocks = store.keys("chamberlab:login-throttle:block:*")
    assert len(blocks) == 1
    assert 0 < store.pttl(blocks[0]) <= 1000
    store.pexpire(blocks[0], 60_000)  # a slow machine's next request still meets the block
    refused = attempt(second, user.email, TEST_PASSWORD)
    assert refused.status_code == 429
    assert refused.headers["retry-after"] == "60"
    keys = [key.decode() for key in store.keys("chamberlab:login-throttle:*")]
    assert not [key for key in keys if "@" in key or "172.16" in key]
    store.delete(blocks[0])
    assert attempt(second, user.email, TEST_PASSWORD).status_code == 200
    assert not store.keys("chamberlab:login-throttle:block:*")


@pytest.mark.parametrize("typed", [TEST_PASSWORD, "x" * 5000 + "@clinic.test"])
def test_what_was_typed_as_an_email_is_never_kept_beyond_a_capped_address(
    typed: str, sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url)
    answer = client.post(LOGIN, json={"email": typed[:254], "password": "whatever it was"})
    assert answer.status_code in (401, 422)
    with session_factory(sqlite_url)() as session:
        details = session.scalars(
            select(AuditEvent.detail).where(AuditEvent.action == "login_failed")
        ).all()
    assert all(TEST_PASSWORD not in (detail or "") for detail in details)
    assert all(len(detail or "") <= 100 for detail in details)


def test_without_redis_the_database_counts_and_log_ins_go_on(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    # Nothing listens on port 1: every Redis call fails at once.
    client = make_client(sqlite_url, redis_url="redis://127.0.0.1:1/0")
    assert attempt(client, user.email, "wrong").status_code == 401
    assert block_lengths_s(sqlite_url) == [1.0]
    prolong_blocks(sqlite_url)
    assert attempt(client, user.email, TEST_PASSWORD).status_code == 429
    unblock(sqlite_url)
    assert attempt(client, user.email, TEST_PASSWORD).status_code == 200
