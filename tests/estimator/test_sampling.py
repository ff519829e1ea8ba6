"""The sampling rate of a recording, and the runs of samples the reader repairs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.io.runs import covered, indices
from estimator.recording import Recording


@settings(max_examples=25)
@given(
    rate_hz=st.floats(1.0, 2000.0),
    blocks=st.integers(1, 6),
    pause_s=st.floats(0.5, 600.0),
    samples=st.integers(50, 5000),
)
def test_the_sampling_rate_ignores_the_pauses_between_blocks(rate_hz, blocks, pause_s, samples):
    block = np.arange(samples) / rate_hz
    starts = np.arange(blocks) * (block[-1] + pause_s)
    t = (starts[:, None] + block[None, :]).ravel()
    recording = Recording(t_s=t, circumference_m=np.zeros(t.size))
    assert (
        recording.sampling_hz == np.float64(rate_hz)
        or abs(recording.sampling_hz - rate_hz) <= 1e-9 * rate_hz
    )
    assert recording.summary()["sampling_hz"] == recording.sampling_hz


def test_a_recording_of_one_sample_has_no_sampling_rate():
    assert Recording(t_s=np.zeros(1), circumference_m=np.zeros(1)).sampling_hz == 0.0


@settings(max_examples=40)
@given(st.lists(st.tuples(st.integers(0, 20), st.integers(1, 20)), max_size=8))
def test_the_indices_of_runs_are_those_the_runs_cover(gaps_and_lengths):
    starts, stops, end = [], [], 0
    for gap, length in gaps_and_lengths:
        starts.append(end + gap)
        stops.append(end + gap + length)
        end = stops[-1]
    starts, stops = np.array(starts, dtype=np.intp), np.array(stops, dtype=np.intp)
    expected = np.flatnonzero(covered(starts, stops, end + 1))
    assert np.array_equal(indices(starts, stops), expected)
