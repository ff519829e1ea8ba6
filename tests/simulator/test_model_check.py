"""The model check's verdict: the misfit against the noise, and the residual's structure."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from simulator.model_check import (
    FAIR_DROP_SHARE,
    GOOD_NOISE_RATIO,
    model_check,
    systematic_rms_m,
)

WINDOWS = [(10.0, 70.0), (100.0, 160.0)]
T_S = np.arange(0.0, 170.0, 0.05)
RANK = {"good": 0, "fair": 1, "poor": 2}


def test_a_noise_like_residual_has_almost_no_smooth_part():
    residual = np.random.default_rng(1).normal(0.0, 1e-4, T_S.size)
    rmse, smooth = systematic_rms_m(T_S, residual, WINDOWS)
    assert rmse == pytest.approx(1e-4, rel=0.05)
    assert smooth < 0.1 * rmse


@given(offset=st.floats(1e-5, 1e-2), slope=st.floats(-1e-4, 1e-4))
def test_a_smooth_misfit_is_all_smooth(offset, slope):
    residual = offset + slope * (T_S - 80.0)
    rmse, smooth = systematic_rms_m(T_S, residual, WINDOWS)
    assert smooth == pytest.approx(rmse, rel=0.05)


def test_samples_off_the_plateaus_and_nan_are_left_out():
    residual = np.where((T_S >= 10.0) & (T_S <= 70.0), 2e-3, 1.0)
    residual[5] = math.nan
    rmse, smooth = systematic_rms_m(T_S, residual, [(10.0, 70.0)])
    assert rmse == pytest.approx(2e-3) and smooth == pytest.approx(2e-3)
    assert all(math.isnan(v) for v in systematic_rms_m(T_S, residual, [(500.0, 600.0)]))


def test_the_three_verdicts():
    noise, drop = 1e-4, 20e-3
    assert model_check(GOOD_NOISE_RATIO * noise, noise, 0.0, drop).verdict == "good"
    structured_small = 0.5 * FAIR_DROP_SHARE * drop
    assert model_check(structured_small, noise, structured_small, drop).verdict == "fair"
    large = 2 * FAIR_DROP_SHARE * drop
    assert model_check(large, noise, 0.1 * large, drop).verdict == "fair"  # noise-like
    assert model_check(large, noise, large, drop).verdict == "poor"


@given(
    rmse=st.floats(0.0, 1e-2),
    more=st.floats(0.0, 1e-2),
    share=st.floats(0.0, 1.0),
    noise=st.floats(1e-6, 1e-3),
    drop=st.floats(0.0, 5e-2),
)
def test_a_larger_misfit_of_the_same_structure_never_fits_better(rmse, more, share, noise, drop):
    small = model_check(rmse, noise, share * rmse, drop)
    large = model_check(rmse + more, noise, share * (rmse + more), drop)
    assert RANK[large.verdict] >= RANK[small.verdict]


def test_no_noise_is_refused_with_the_values():
    with pytest.raises(ValueError, match="positive noise"):
        model_check(1e-3, 0.0, 0.0, 1e-2)
