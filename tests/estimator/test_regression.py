"""Robust line fits and the correlation-aware standard errors behind the split."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import toeplitz
from scipy.ndimage import median_filter
from scipy.signal import lfilter
from scipy.signal.windows import tukey

from estimator.regression import (
    _ar_model,
    _step_up,
    line_absorption,
    noise_model,
    restore_absorbed,
    robust_fit,
    running_medians,
)


def _design(n):
    t = np.arange(n) * 0.5
    return t, np.column_stack([np.ones(n), t])


@settings(max_examples=30)
@given(intercept=st.floats(-1.0, 1.0), slope=st.floats(-1e-3, 1e-3), n=st.integers(12, 600))
def test_an_exact_line_is_recovered_exactly(intercept, slope, n):
    t, design = _design(n)
    fit = robust_fit(design, intercept + slope * t, min_scale=1e-9)
    assert fit.coefficients[0] == pytest.approx(intercept, abs=1e-9)
    assert fit.coefficients[1] == pytest.approx(slope, abs=1e-11)
    assert fit.rejected == 0


@settings(max_examples=20)
@given(seed=st.integers(0, 10_000), share=st.floats(0.01, 0.1))
def test_outliers_are_rejected_and_do_not_move_the_line(seed, share):
    rng = np.random.default_rng(seed)
    t, design = _design(300)
    y = 0.5 - 2e-4 * t + 0.01 * rng.standard_normal(t.size)
    hit = rng.random(t.size) < share
    y[hit] += rng.choice([-1.0, 1.0], np.count_nonzero(hit)) * rng.uniform(0.2, 2.0, hit.sum())
    fit = robust_fit(design, y)
    assert fit.rejected >= np.count_nonzero(hit)
    assert fit.coefficients[1] == pytest.approx(-2e-4, abs=5e-5)


def _ar1(rng, n, rho, sigma):
    innovations = rng.standard_normal(n)
    innovations[0] /= np.sqrt(1 - rho**2)
    return lfilter([sigma * np.sqrt(1 - rho**2)], [1.0, -rho], innovations)


def test_the_noise_model_finds_the_correlation_of_ar1_noise():
    rng = np.random.default_rng(5)
    model = noise_model([_ar1(rng, 4000, 0.8, 1.0) for _ in range(3)], 10)
    gamma = model.autocovariance
    assert gamma[0] == pytest.approx(1.0, rel=0.15)
    assert gamma[1] / gamma[0] == pytest.approx(0.8, abs=0.03)
    assert gamma[5] / gamma[0] == pytest.approx(0.8**5, abs=0.05)
    assert model.innovation_variance == pytest.approx(1 - 0.8**2, rel=0.1)


def test_white_noise_gives_the_textbook_variance_of_the_mean():
    rng = np.random.default_rng(6)
    model = noise_model([rng.standard_normal(5000)], 10)
    assert model.variance_of_mean(100) == pytest.approx(1 / 100, rel=0.1)


def test_slope_standard_errors_are_calibrated_under_correlated_noise():
    rng = np.random.default_rng(7)
    t, design = _design(300)
    z = []
    for _ in range(200):
        y = 1e-4 * t + _ar1(rng, t.size, 0.75, 0.02) + 0.005 * rng.standard_normal(t.size)
        fit = robust_fit(design, y)
        se = np.sqrt(fit.covariance(noise_model([fit.psi], 10))[1, 1])
        z.append((fit.coefficients[1] - 1e-4) / se)
    coverage = np.mean(np.abs(z) < 1.96)
    assert 0.9 <= coverage <= 0.99


@settings(max_examples=15)
@given(n=st.integers(8, 120), lags=st.integers(1, 12), rho=st.floats(-0.9, 0.95))
def test_the_absorption_kernel_is_what_a_tapered_line_takes_out_of_the_noise(n, lags, rho):
    # Against the n × n matrices themselves: Σ_t (PΓ + ΓPᵀ − PΓPᵀ)_{t,t+l}.
    prior = tukey(n, 0.5) + 0.01
    design = np.column_stack([np.ones(n), np.arange(n)])
    weighted = design * prior[:, None]
    hat = design @ np.linalg.solve(design.T @ weighted, weighted.T)
    gamma = rho ** np.arange(n)
    big = toeplitz(gamma)
    lost = hat @ big + big @ hat.T - hat @ big @ hat.T
    lags = min(lags, n)
    expected = [np.trace(lost, offset=lag) for lag in range(lags)]
    assert line_absorption(prior, lags) @ gamma == pytest.approx(expected, rel=1e-9, abs=1e-9)


def _short_fit_z(rng, restore: bool, points: int = 120) -> float:
    """(slope − truth) / SE of one of three tapered line fits to AR(1) + white noise, the
    noise model pooled over the three."""
    t, design = _design(points)
    fits = [
        robust_fit(
            design,
            1e-4 * t + _ar1(rng, t.size, 0.8, 0.02) + 0.01 * rng.standard_normal(t.size),
            taper=tukey(t.size, 0.5),
        )
        for _ in range(3)
    ]
    model = noise_model([f.psi for f in fits], 12, 6)
    if restore:
        model = restore_absorbed(model, [line_absorption(tukey(t.size, 0.5), 13)] * 3)
    fit = fits[0]
    return (fit.coefficients[1] - 1e-4) / np.sqrt(fit.covariance(model)[1, 1])


def test_giving_back_the_absorbed_noise_calibrates_short_windows():
    # Short windows of slow noise: the residuals lack much of it, and so would the SE.
    raw = [_short_fit_z(np.random.default_rng(seed), False) for seed in range(300)]
    restored = [_short_fit_z(np.random.default_rng(seed), True) for seed in range(300)]
    assert np.mean(np.abs(raw) < 1.96) < 0.9
    assert 0.92 <= np.mean(np.abs(restored) < 1.96) <= 0.98


def test_white_noise_needs_only_the_degrees_of_freedom_back():
    rng = np.random.default_rng(8)
    t, design = _design(40)
    fits = [robust_fit(design, rng.standard_normal(t.size)) for _ in range(200)]
    model = noise_model([f.psi for f in fits], 0)
    restored = restore_absorbed(model, [line_absorption(np.ones(t.size), 1)] * len(fits))
    # The residuals of a line through n points keep (n − 2)/n of the variance.
    assert restored.autocovariance[0] == pytest.approx(model.autocovariance[0] * 40 / 38, rel=1e-3)


@settings(max_examples=40)
@given(
    seed=st.integers(0, 10_000),
    rows=st.integers(1, 4),
    n=st.integers(1, 300),
    half=st.integers(0, 8),
    ties=st.booleans(),
)
def test_running_medians_are_the_nearest_mode_median_filter(seed, rows, n, half, ties):
    rng = np.random.default_rng(seed)
    values = rng.standard_normal((rows, n))
    if ties:  # repeated values, as bins of a coarse gauge give
        values = np.round(values, 1)
    size = 2 * half + 1
    expected = median_filter(values, size=(1, size), mode="nearest")
    assert np.array_equal(running_medians(values, size), expected)
    assert np.array_equal(running_medians(values[0], size), expected[0])


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.floats(-0.9, 0.9), min_size=0, max_size=12),
    st.floats(1e-6, 10.0),
    st.integers(2, 300),
)
def test_the_ar_autocovariance_is_the_impulse_responses_sum(reflections, variance, count):
    """γ(l) from the Yule–Walker equations read the other way equals σ² Σ_j h_j h_{j+l}
    summed over the impulse response h of 1/A(z) (poles inside radius 0.99: it decays
    well within the reference's length)."""
    polynomial = _step_up(reflections)
    # Poles well inside the unit circle, so that the reference's sum converges in its length.
    assume(polynomial.size == 1 or np.max(np.abs(np.roots(polynomial))) < 0.99)
    exact = _ar_model(polynomial, variance, count).autocovariance
    impulse = lfilter([1.0], polynomial, np.eye(1, 20000).ravel())
    summed = variance * np.array(
        [impulse[: impulse.size - lag] @ impulse[lag:] for lag in range(count)]
    )
    assert exact.shape == (count,)
    np.testing.assert_allclose(exact, summed, rtol=1e-8, atol=1e-10 * summed[0])


def test_a_polynomial_on_the_edge_of_stationarity_still_gets_an_autocovariance():
    polynomial = _step_up([0.5, 1.0])  # a reflection of 1: a noise-free oscillation
    gamma = _ar_model(polynomial, 1.0, 50).autocovariance
    assert gamma.shape == (50,) and np.all(np.isfinite(gamma)) and gamma[0] > 0
