"""The audit trail's hash chain: one chain across server processes, and every kind of
tampering named by ``chamberlab audit verify`` at the first row it breaks."""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, pool, text

from app.audit.chain import audit_key, verify_chain
from app.audit.service import record_event, record_views
from app.cli import main
from app.core.config import get_settings, load_settings
from app.core.db import dispose_engines, session_factory
from app.core.migrate import upgrade_database
from tests.support.services import (
    ScratchDatabase,
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    require,
)

PROCESSES = 4
EVENTS_PER_PROCESS = 25


class Nobody:
    id = None


@pytest.fixture
def chain_db() -> Iterator[ScratchDatabase]:
    """A migrated PostgreSQL database of the test's own: tampering must not touch others'."""
    require(ensure_postgres(), "PostgreSQL")
    database = create_scratch_database("chamberlab_chain")
    upgrade_database(database.url)
    yield database
    dispose_engines()
    drop_scratch_database(database)


def write_events(database_url: str, worker: int) -> None:
    """One server process's share: single rows through the unit of work and list views."""
    dispose_engines()  # a forked process opens its own connections
    for number in range(EVENTS_PER_PROCESS):
        with session_factory(database_url)() as session:
            record_event(
                session,
                actor=None,
                action="view",
                entity_type="patient",
                entity_id=number,
                new={"worker": worker, "ratio": 0.1 * number},
            )
            if number % 5 == 0:
                record_views(session, actor=Nobody(), entity_type="visit", shown=[(1, 2), (3, 4)])
            session.commit()


def report_for(database_url: str):
    settings = load_settings(database_url=database_url)
    engine = create_engine(database_url, poolclass=pool.NullPool)
    try:
        with engine.connect() as connection:
            return verify_chain(connection, audit_key(settings))
    finally:
        engine.dispose()


def as_owner(database_url: str, *statements: str) -> None:
    """What someone holding the owner's credentials can do: switch the guard off and edit."""
    engine = create_engine(database_url, poolclass=pool.NullPool)
    try:
        with engine.begin() as connection:
            connection.execute(text("ALTER TABLE audit_event DISABLE TRIGGER USER"))
            for statement in statements:
                connection.execute(text(statement))
            connection.execute(text("ALTER TABLE audit_event ENABLE TRIGGER USER"))
    finally:
        engine.dispose()


def test_concurrent_server_processes_form_one_chain(chain_db: ScratchDatabase) -> None:
    context = multiprocessing.get_context("fork")
    workers = [
        context.Process(target=write_events, args=(chain_db.url, n)) for n in range(PROCESSES)
    ]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
        assert worker.exitcode == 0
    report = report_for(chain_db.url)
    assert report.intact, report.problem
    per_process = EVENTS_PER_PROCESS + 2 * len(range(0, EVENTS_PER_PROCESS, 5))
    assert report.checked == PROCESSES * per_process


def seeded(database_url: str) -> list[int]:
    with session_factory(database_url)() as session:
        for action in ("create", "delete", "view", "view"):
            record_event(session, actor=None, action=action, entity_type="patient", entity_id=7)
            session.commit()
    engine = create_engine(database_url, poolclass=pool.NullPool)
    with engine.connect() as connection:
        ids = list(connection.execute(text("SELECT id FROM audit_event ORDER BY id")).scalars())
    engine.dispose()
    return ids


def test_a_changed_row_is_named(chain_db: ScratchDatabase) -> None:
    ids = seeded(chain_db.url)
    assert report_for(chain_db.url).intact
    as_owner(chain_db.url, f"UPDATE audit_event SET action = 'view' WHERE id = {ids[1]}")
    report = report_for(chain_db.url)
    assert report.broken_at == ids[1]
    assert "content does not match" in (report.problem or "")
    assert report.checked == 1


def test_a_removed_row_is_named_at_the_row_after_it(chain_db: ScratchDatabase) -> None:
    ids = seeded(chain_db.url)
    as_owner(chain_db.url, f"DELETE FROM audit_event WHERE id = {ids[1]}")
    report = report_for(chain_db.url)
    assert report.broken_at == ids[2]
    assert "link does not match" in (report.problem or "")


def test_a_row_slipped_in_without_the_key_is_named(chain_db: ScratchDatabase) -> None:
    ids = seeded(chain_db.url)
    as_owner(
        chain_db.url,
        "INSERT INTO audit_event (occurred_at, action, entity_type, prev_digest, digest) "
        f"SELECT now(), 'view', 'patient', digest, repeat('0', 64) FROM audit_event "
        f"WHERE id = {ids[-1]}",
    )
    report = report_for(chain_db.url)
    assert report.broken_at is not None and report.broken_at > ids[-1]
    assert report.checked == len(ids)


@pytest.fixture
def verify_env(
    chain_db: ScratchDatabase, monkeypatch: pytest.MonkeyPatch
) -> Iterator[ScratchDatabase]:
    monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", chain_db.url)
    get_settings.cache_clear()
    yield chain_db
    get_settings.cache_clear()


def test_the_verify_command_counts_an_intact_chain_and_names_a_break(
    verify_env: ScratchDatabase, capsys: pytest.CaptureFixture[str]
) -> None:
    ids = seeded(verify_env.url)
    assert main(["audit", "verify"]) == 0
    assert f"intact: {len(ids)} rows" in capsys.readouterr().out
    as_owner(verify_env.url, f"UPDATE audit_event SET detail = 'edited' WHERE id = {ids[2]}")
    assert main(["audit", "verify"]) == 1
    out = capsys.readouterr().out
    assert f"BROKEN at row {ids[2]}" in out and "content does not match" in out


def test_a_wrong_key_does_not_verify(
    verify_env: ScratchDatabase, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    ids = seeded(verify_env.url)
    monkeypatch.setenv("CHAMBERLAB_AUDIT_KEY", "another-key-QJ3kL9pZx2Vb7Nm4Tr8Wy1Hs6Df0Gc5")
    get_settings.cache_clear()
    assert main(["audit", "verify"]) == 1
    out = capsys.readouterr().out
    assert f"row {ids[0]}" in out and "CHAMBERLAB_AUDIT_KEY" in out


def test_the_embedded_database_keeps_its_own_key_owner_only(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'var' / 'chamberlab.db'}"
    (tmp_path / "var").mkdir()
    upgrade_database(url)
    settings = load_settings(database_url=url, audit_key=None)
    key = audit_key(settings)
    assert audit_key(settings) == key and len(key) >= 32
    assert (tmp_path / "var" / "audit.key").stat().st_mode & 0o777 == 0o600
