"""No cell of an export opens as a formula, whether the spreadsheet splits on ',' or ';'.

The CSV is written by the export's own path on both databases (PostgreSQL's COPY,
Python elsewhere) and read back with both separators, as English and German or
French Excel would.
"""

from __future__ import annotations

import csv
import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import (
    Column,
    Engine,
    Float,
    MetaData,
    String,
    Table,
    create_engine,
    insert,
    literal,
    select,
)
from sqlalchemy.orm import Session

from app.core.db import get_engine
from app.exports.cohort import query_csv
from app.exports.sql import CELL_BOUNDARIES, FORMULA_STARTS, safe_text

PAYLOAD = "Lymphoedema;=cmd|' /C calc'!A0;"
SEPARATORS = (",", ";")

# Text a database can hold (no NUL), made of the characters that matter most of the time.
TRICKY = st.sampled_from([*FORMULA_STARTS, *CELL_BOUNDARIES, "'", " ", "a", "1", "|"])
TEXTS = st.one_of(
    st.text(alphabet=st.characters(blacklist_characters="\x00"), max_size=30),
    st.lists(TRICKY, max_size=16).map("".join),
)


@pytest.fixture(params=["sqlite", "postgres"])
def engine(request: pytest.FixtureRequest) -> Engine:
    if request.param == "sqlite":
        return create_engine("sqlite://")
    return get_engine(request.getfixturevalue("postgres_url"))


def exported(engine: Engine, texts: list[str]) -> str:
    """A CSV of ``texts`` (stored in a table, as the export's are) and a negative number, as
    the export writes it (its rows begin with a text, the study code, as the cohort's do)."""
    table = Table(
        "cells",
        MetaData(),
        *(Column(f"t{i}", String) for i in range(len(texts))),
        prefixes=["TEMPORARY"],
    )
    with engine.connect() as connection:
        table.create(connection)
        try:
            connection.execute(insert(table).values(texts))
            query = select(
                *(safe_text(column).label(column.name) for column in table.columns),
                literal(-1.5, Float()).label("n"),
            )
            with Session(bind=connection) as session:
                chunks = query_csv(session, query, [c.name for c in table.columns])
                return "".join(c.decode() if isinstance(c, bytes) else c for c in chunks)
        finally:
            connection.rollback()  # the rows, on both; and the table, on PostgreSQL
            table.drop(connection, checkfirst=True)
            connection.commit()


def is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def formula_cells(text: str) -> list[str]:
    """The cells that a spreadsheet would run, read with each separator."""
    found = []
    for separator in SEPARATORS:
        for row in csv.reader(io.StringIO(text, newline=""), delimiter=separator):
            found += [c for c in row if c.startswith(FORMULA_STARTS) and not is_number(c)]
    return found


def test_the_reported_payload_stays_one_text_cell(engine: Engine) -> None:
    text = exported(engine, [PAYLOAD, "plain"])
    assert formula_cells(text) == []
    rows = list(csv.reader(io.StringIO(text, newline=""), delimiter=","))
    assert rows == [["Lymphoedema;'=cmd|' /C calc'!A0;", "plain", "-1.5"]]
    # Quoted, so that ';' does not split it either.
    assert text.startswith('"Lymphoedema;')


def test_no_text_opens_as_a_formula_with_either_separator(engine: Engine) -> None:
    @settings(max_examples=150, deadline=None)
    @given(texts=st.lists(TEXTS, min_size=1, max_size=3))
    def check(texts: list[str]) -> None:
        text = exported(engine, texts)
        assert formula_cells(text) == []
        (row,) = list(csv.reader(io.StringIO(text, newline=""), delimiter=","))
        # Read with its own separator, each text is whole, with apostrophes added only.
        assert [c.replace("'", "") for c in row[:-1]] == [t.replace("'", "") for t in texts]

    check()
