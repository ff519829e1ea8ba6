"""The longest gap around each hold, all holds at once, is the one found hold by hold."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.segments import longest_gaps_s


def _longest_gap_s(t: np.ndarray, low_s: float, high_s: float) -> float:
    """One interval's longest gap, written out bin by bin (the reference)."""
    inside = [float(v) for v in t]
    if not inside:
        return max(0.0, high_s - low_s)
    before = [v for v in inside if v < low_s]
    after = [v for v in inside if v >= high_s]
    around = (
        ([before[-1]] if before else [])
        + [v for v in inside if low_s <= v < high_s]
        + ([after[0]] if after else [])
    )
    if len(around) < 2:
        return max(0.0, high_s - low_s)
    steps = [b - a for a, b in pairwise(around) if b > low_s and a < high_s]
    return max([0.0, *steps, max(around[0] - low_s, 0.0), max(high_s - around[-1], 0.0)])


TIMES = st.lists(st.floats(0, 100, allow_nan=False), max_size=40).map(
    lambda values: np.array(sorted(set(values)))
)
INTERVAL = st.tuples(st.floats(-10, 110), st.floats(0, 60)).map(lambda x: (x[0], x[0] + x[1]))


@settings(max_examples=300, deadline=None)
@given(TIMES, st.lists(INTERVAL, min_size=1, max_size=8))
def test_each_intervals_longest_gap_is_the_one_found_alone(t, intervals):
    low = np.array([a for a, _ in intervals])
    high = np.array([b for _, b in intervals])
    found = longest_gaps_s(t, low, high)
    expected = [_longest_gap_s(t, a, b) for a, b in intervals]
    np.testing.assert_allclose(found, expected, rtol=0, atol=1e-12)


def test_a_gap_inside_a_regular_recording_is_its_length():
    t = np.concatenate([np.arange(0, 50, 0.5), np.arange(80, 120, 0.5)])
    found = longest_gaps_s(t, np.array([10.0, 40.0, 90.0]), np.array([30.0, 100.0, 130.0]))
    np.testing.assert_allclose(found, [0.5, 30.5, 10.5])
