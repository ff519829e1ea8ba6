"""Figures as JSON inside a page: numbers that JSON has no word for become null, numpy
values plain numbers, and nothing in them can end the script element."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from app.web.charts import figure_json

NUMBERS = st.floats(allow_nan=True, allow_infinity=True)
TEXTS = st.text(max_size=12)
VALUES = st.recursive(
    NUMBERS | TEXTS | st.integers() | st.none(),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(TEXTS, inner, max_size=4),
    max_leaves=20,
)


def finite_or_none(value: object) -> object:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(item) for item in value]
    return value


@given(VALUES)
def test_the_json_reads_back_as_the_figure_with_null_for_every_non_finite_number(
    value: object,
) -> None:
    text = str(figure_json({"data": value}))
    assert "<" not in text and ">" not in text and "&" not in text
    assert json.loads(text) == {"data": finite_or_none(value)}


def test_numpy_values_and_gaps_in_a_line() -> None:
    figure = {"x": np.array([1.0, np.nan, 3.0]), "y": [np.float64("nan"), np.float32(2.5)],
              "name": "NaN </script>"}  # fmt: skip
    assert json.loads(str(figure_json(figure))) == {
        "x": [1.0, None, 3.0], "y": [None, 2.5], "name": "NaN </script>",
    }  # fmt: skip
