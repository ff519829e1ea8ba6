"""Cells to numbers: a unit factor applied while reading changes nothing but the scale, and
one comparison pass tells a clean time column."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.errors import RecordingError
from estimator.io.header import ColumnHeader
from estimator.io.table import RowLocator
from estimator.io.timeline import is_clean_time
from estimator.io.values import SCALE_CHUNK, numeric_values

HEADER = ColumnHeader("Umfang [mm]", "Umfang", "mm")
ROWS = RowLocator((0,), (2,))


def _read(values, scale=None):
    return numeric_values(pd.Series(values), HEADER, ROWS, ".", scale)


@settings(max_examples=60, deadline=None)
@given(
    size=st.integers(1, 3 * SCALE_CHUNK),
    scale=st.sampled_from([1e-3, 1e-2, 1.0, 133.322387415]),
    missing=st.lists(st.floats(0.0, 1.0), max_size=5),
    seed=st.integers(0, 2**16),
)
def test_scaling_while_reading_equals_scaling_afterwards(size, scale, missing, seed):
    values = np.random.default_rng(seed).uniform(-500.0, 900.0, size)
    values[[int(share * (size - 1)) for share in missing]] = np.nan
    plain, plain_complete = _read(values)
    scaled, complete = _read(values, scale)
    np.testing.assert_array_equal(scaled, plain * scale)
    assert complete == plain_complete == (not missing)
    assert not np.shares_memory(scaled, plain)  # a new array, free to repair in place


@pytest.mark.parametrize("scale", [None, 1e-3])
@pytest.mark.parametrize("at", [0, SCALE_CHUNK - 1, SCALE_CHUNK, 2 * SCALE_CHUNK + 5])
def test_an_infinite_cell_is_named_by_its_line_whatever_the_scale(scale, at):
    values = np.linspace(500.0, 600.0, 2 * SCALE_CHUNK + 10)
    values[at] = -np.inf
    message = rf"line {at + 2}, column 'Umfang \[mm\]': the value -inf is not finite"
    with pytest.raises(RecordingError, match=message):
        _read(values, scale)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(-1e6, 1e6), st.just(np.nan), st.just(np.inf), st.just(-np.inf)),
        max_size=12,
    ),
    st.booleans(),
)
def test_a_clean_time_is_complete_finite_and_strictly_increasing(values, sort):
    t = np.array(sorted(values) if sort else values, dtype=float)
    expected = t.size >= 2 and bool(np.all(np.isfinite(t))) and bool(np.all(np.diff(t) > 0))
    assert is_clean_time(t) == expected
