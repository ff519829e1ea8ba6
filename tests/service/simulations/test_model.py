"""The simulation_run table: built by migration 0003 on SQLite and PostgreSQL, matching the
model exactly, undone cleanly, and refusing unknown states."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from alembic import command
from sqlalchemy import create_engine, inspect, pool, text
from sqlalchemy.exc import IntegrityError

import app.simulations.models  # noqa: F401  (the table is in the metadata that check compares)
from app.core.migrate import alembic_config, downgrade_database, upgrade_database
from tests.service.simulations.conftest import SimulationClinic
from tests.support.services import (
    ScratchDatabase,
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    require,
)


def tables(url: str) -> set[str]:
    engine = create_engine(url, poolclass=pool.NullPool)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


@pytest.fixture
def empty_postgres() -> Iterator[ScratchDatabase]:
    require(ensure_postgres(), "PostgreSQL")
    database = create_scratch_database("chamberlab_simulation_migration")
    yield database
    drop_scratch_database(database)


def migrate_up_and_down(url: str) -> None:
    upgrade_database(url)
    assert "simulation_run" in tables(url)
    command.check(alembic_config(url))  # the migration builds exactly the model's table
    downgrade_database(url, "0002")
    assert "simulation_run" not in tables(url)
    assert {"analysis_run", "recording"} <= tables(url)
    upgrade_database(url)
    assert "simulation_run" in tables(url)


def test_sqlite_migrates_up_and_down(tmp_path) -> None:
    migrate_up_and_down(f"sqlite:///{tmp_path / 'm.db'}")


def test_postgres_migrates_up_and_down(empty_postgres: ScratchDatabase) -> None:
    migrate_up_and_down(empty_postgres.url)


@pytest.mark.parametrize(
    ("column", "value"), [("status", "paused"), ("kind", "guess"), ("progress", 1.5)]
)
def test_the_table_refuses_unknown_states(analysed: SimulationClinic, column, value) -> None:
    simulation_id = analysed.new_simulation()
    with analysed.context.sessions() as session, pytest.raises(IntegrityError):
        session.execute(
            text(f"UPDATE simulation_run SET {column} = :value WHERE id = :id"),
            {"value": value, "id": simulation_id},
        )
        session.commit()


def test_deleting_the_analysis_run_deletes_its_simulations(analysed: SimulationClinic) -> None:
    simulation_id = analysed.new_simulation()
    with analysed.context.sessions() as session:
        run_id = analysed.analysis["id"]
        session.execute(text("DELETE FROM analysis_run WHERE id = :id"), {"id": run_id})
        session.commit()
    assert analysed.simulation(simulation_id) is None
