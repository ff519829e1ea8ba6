"""``among_ids`` selects exactly the rows whose column is among the ids, on both databases."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import Column, Integer, MetaData, Table, insert, select

from app.core.db import among_ids, get_engine, session_factory

ROWS = 300
probe_table = Table("among_ids_probe", MetaData(), Column("id", Integer, primary_key=True))


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest) -> Iterator[str]:
    url = request.getfixturevalue("sqlite_url" if request.param == "sqlite" else "postgres_url")
    engine = get_engine(url)
    probe_table.create(engine)
    with engine.begin() as connection:
        connection.execute(insert(probe_table), [{"id": n} for n in range(ROWS)])
    yield url
    probe_table.drop(engine)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(ids=st.lists(st.integers(min_value=-5, max_value=ROWS + 5), max_size=400))
def test_it_selects_exactly_the_rows_among_the_ids(database_url: str, ids: list[int]) -> None:
    with session_factory(database_url)() as session:
        query = select(probe_table.c.id).where(among_ids(session, probe_table.c.id, ids))
        found = sorted(session.scalars(query))
    assert found == sorted({n for n in ids if 0 <= n < ROWS})
