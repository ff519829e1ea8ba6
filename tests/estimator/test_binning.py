"""Bin means: the regular-sampling fast path gives the bins a plain search for edges gives,
and the binned view of a recording holds every channel in the same bins."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.binning import bin_means, bin_width_s, sample_spacing_s
from estimator.recording import Recording


def _reference_means(t_s, width_s, values):
    """Bin means by the definition: a binary search for each edge, then a mean per bin."""
    first = t_s[0] - 0.5 * min(sample_spacing_s(t_s), width_s)
    edges = first + width_s * np.arange(int((t_s[-1] - first) / width_s) + 1)
    bins = list(pairwise(np.append(np.unique(np.searchsorted(t_s, edges)), t_s.size)))
    return (
        np.array([t_s[a:z].mean() for a, z in bins]),
        np.array([values[a:z].mean() for a, z in bins]),
    )


@st.composite
def time_axes(draw):
    """Regular axes (exact or rounded to the 4 decimals files carry), jittered ones and
    ones with a pause, at rates from 1 Hz to 1 kHz."""
    rate = draw(st.sampled_from([1.0, 5.0, 10.0, 37.0, 100.0, 250.0, 1000.0]))
    samples = draw(st.integers(2, 3000))
    t = np.arange(samples) / rate + draw(st.floats(0.0, 100.0))
    kind = draw(st.sampled_from(["exact", "rounded", "jittered", "paused"]))
    if kind == "rounded":
        t = np.round(t, 4)
    elif kind == "jittered":
        seed = draw(st.integers(0, 2**16))
        t = t + np.random.default_rng(seed).uniform(-0.3, 0.3, samples) / rate
    elif kind == "paused":
        t[draw(st.integers(1, samples - 1)) :] += draw(st.floats(0.5, 30.0))
    return t


@settings(max_examples=150, deadline=None)
@given(t_s=time_axes(), width_choice=st.sampled_from(["matched", "odd"]), seed=st.integers(0, 99))
def test_bin_means_are_the_means_of_the_samples_between_the_edges(t_s, width_choice, seed):
    width = bin_width_s(t_s) if width_choice == "matched" else 0.37
    values = np.random.default_rng(seed).standard_normal(t_s.size)
    t, (v,) = bin_means(t_s, width, values)
    expected_t, expected_v = _reference_means(t_s, width, values)
    np.testing.assert_allclose(t, expected_t, rtol=1e-12)
    np.testing.assert_allclose(v, expected_v, rtol=1e-9, atol=1e-12)


def test_the_binned_view_holds_every_channel_in_the_same_bins_once():
    t = np.arange(0.0, 120.0, 0.01)
    c = 0.5 + 1e-3 * np.sin(t)
    p = 100.0 * (t > 60.0)
    recording = Recording(t_s=t, circumference_m=c, pressure_pa=p)
    bins = recording.binned
    assert bins is recording.binned
    assert bins.width_s == pytest.approx(0.5)
    expected_t, (expected_c, expected_p) = bin_means(t, bins.width_s, c, p)
    np.testing.assert_array_equal(bins.t_s, expected_t)
    np.testing.assert_array_equal(bins.circumference_m, expected_c)
    np.testing.assert_array_equal(bins.pressure_pa, expected_p)
    assert Recording(t_s=t, circumference_m=c).binned.pressure_pa is None
