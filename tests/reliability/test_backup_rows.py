"""A row written to a backup line reads back as the same values, typed by the schema."""

from __future__ import annotations

from datetime import UTC, date, datetime

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.backup.manifest import BackupError
from app.backup.rows import SQL_NULL_SUFFIX, decode_row, encode_row
from app.backup.service import tables

TABLES = {table.name: table for table in tables()}

instants = st.datetimes(
    min_value=datetime(1900, 1, 1), max_value=datetime(2200, 1, 1), timezones=st.just(UTC)
)
json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=12,
)


@given(
    created=instants,
    finished=st.none() | instants,
    parameters=st.dictionaries(st.text(max_size=8), json_values, max_size=5),
    result=json_values,
    result_is_sql_null=st.booleans(),
    mu=st.none() | st.floats(allow_nan=False),
)
def test_a_run_row_survives_the_round_trip(
    created, finished, parameters, result, result_is_sql_null, mu
):
    table = TABLES["analysis_run"]
    row = {
        "id": 7,
        "created_at": created,
        "finished_at": finished,
        "parameters": parameters,
        "result": None if result_is_sql_null else result,
        "mu_kpa": mu,
        "parameters" + SQL_NULL_SUFFIX: False,
        "result" + SQL_NULL_SUFFIX: result_is_sql_null,
    }

    decoded = decode_row(table, encode_row(row))

    expected = {key: value for key, value in row.items() if not key.endswith(SQL_NULL_SUFFIX)}
    if result_is_sql_null:
        del expected["result"]  # left out, so that the insert writes SQL NULL
    assert decoded == expected


@given(born=st.dates(min_value=date(1900, 1, 1), max_value=date(2100, 1, 1)))
def test_a_date_column_reads_back_as_a_date(born: date):
    decoded = decode_row(TABLES["patient"], encode_row({"date_of_birth": born}))
    assert decoded == {"date_of_birth": born}


def test_a_column_the_schema_lacks_is_refused():
    with pytest.raises(BackupError, match=r"unknown columns \['shoe_size'\]"):
        decode_row(TABLES["patient"], '{"shoe_size": 42}')
