"""The cells come back as one ``pandas.read_csv`` pass with the missing marks gives them."""

from __future__ import annotations

import io

import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.io.cells import read_cells
from estimator.io.dialect import MISSING_MARKS

NUMBER = st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: f"{v:.4f}")
CELL = st.one_of(
    NUMBER,
    NUMBER,
    NUMBER,
    st.sampled_from(MISSING_MARKS),
    st.sampled_from(["12:00:01", "inf", "-inf", " 1.5", "abc", "1e3", "7"]),
)


def _reference(text: str, sep: str, n_fields: int) -> pd.DataFrame:
    """The single pass with the marks that ``read_cells`` must match."""
    return pd.read_csv(
        io.StringIO(text),
        sep=sep,
        header=None,
        names=range(n_fields),
        na_values=list(MISSING_MARKS),
        keep_default_na=False,
        skip_blank_lines=False,
        engine="c",
    )


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 4).flatmap(
        lambda n: st.tuples(
            st.just(n),
            st.lists(st.lists(CELL, min_size=n, max_size=n), min_size=1, max_size=30),
        )
    ),
    st.sampled_from([",", ";", "\t"]),
)
def test_cells_match_one_pass_that_looks_for_the_missing_marks(table, sep):
    n_fields, rows = table
    text = "".join(sep.join(row) + "\n" for row in rows)
    expected = _reference(text, sep, n_fields)
    stream = io.StringIO(text)
    frame = read_cells(
        stream,
        name="cells.csv",
        sep=sep,
        decimal=".",
        skiprows=0,
        n_fields=n_fields,
        encoding=None,
    )
    pd.testing.assert_frame_equal(frame, expected)


def test_a_blank_line_and_a_missing_mark_read_as_missing_from_a_file(tmp_path):
    path = tmp_path / "gaps.csv"
    path.write_text("1.0,2.0\n\n3.0,NA\n4.0,5.0\n")
    frame = read_cells(
        str(path), name="gaps.csv", sep=",", decimal=".", skiprows=0, n_fields=2, encoding="utf-8"
    )
    assert frame[0].isna().tolist() == [False, True, False, False]
    assert frame[1].isna().tolist() == [False, True, True, False]
    assert frame[1].dtype == float
