"""Fits of several holds stacked into one padded problem give each hold's own answer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import toeplitz
from scipy.signal import lfilter
from scipy.signal.windows import tukey

from estimator.regression import (
    covariances,
    noise_model,
    robust_fit,
    robust_fits,
    robust_scale,
    robust_scales,
    row_medians,
    stacked_rows,
    trend_lines,
)

lengths = st.lists(st.integers(12, 300), min_size=1, max_size=6)


def _noisy_lines(seed, sizes):
    """Creep-like lines with correlated noise and a few spikes, one per size."""
    rng = np.random.default_rng(seed)
    designs, ys = [], []
    for n in sizes:
        t = 0.5 * np.arange(n)
        noise = lfilter([1.0], [1.0, -0.7], 1e-4 * rng.standard_normal(n))
        y = 0.5 - 2e-6 * t + noise
        y[rng.random(n) < 0.03] += 5e-3
        designs.append(np.column_stack([np.ones(n), t]))
        ys.append(y)
    return designs, ys


@settings(max_examples=15)
@given(seed=st.integers(0, 10_000), sizes=lengths)
def test_stacked_robust_fits_equal_the_fits_one_by_one(seed, sizes):
    designs, ys = _noisy_lines(seed, sizes)
    tapers = [tukey(n, 0.5) for n in sizes]
    stacked = robust_fits(designs, ys, tapers=tapers, min_scale=1e-6)
    for design, y, taper, fit in zip(designs, ys, tapers, stacked, strict=True):
        alone = robust_fit(design, y, taper=taper, min_scale=1e-6)
        # Equal to round-off: the padding changes only the order of the sums (a slope near
        # zero has no relative precision, hence the absolute floor far below any creep).
        np.testing.assert_allclose(fit.coefficients, alone.coefficients, rtol=1e-9, atol=1e-13)
        assert fit.scale == pytest.approx(alone.scale, rel=1e-9)
        assert fit.rejected == alone.rejected
        np.testing.assert_array_equal(fit.outlying, alone.outlying)
        np.testing.assert_allclose(fit.psi, alone.psi, rtol=1e-8, atol=1e-12)
        assert fit.residuals.shape == y.shape


@settings(max_examples=15)
@given(seed=st.integers(0, 10_000), sizes=lengths)
def test_stacked_covariances_equal_each_fits_own(seed, sizes):
    designs, ys = _noisy_lines(seed, sizes)
    fits = robust_fits(designs, ys)
    noise = noise_model([f.psi for f in fits], 5)
    stacked = covariances(fits, noise)
    for fit, covariance in zip(fits, stacked, strict=True):
        np.testing.assert_allclose(covariance, fit.covariance(noise), rtol=1e-9)


@settings(max_examples=20)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(3, 40), min_size=1, max_size=8))
def test_trend_lines_are_least_squares_slopes_with_the_toeplitz_variance(seed, sizes):
    rng = np.random.default_rng(seed)
    noise = noise_model([lfilter([1.0], [1.0, -0.6], rng.standard_normal(400))], 4)
    windows = [(np.sort(rng.uniform(0, 20, n)) + 100, rng.standard_normal(n)) for n in sizes]
    slopes, errors = trend_lines(windows, noise)
    for (t, y), slope, error in zip(windows, slopes, errors, strict=True):
        assert slope == pytest.approx(np.polyfit(t, y, 1)[0], rel=1e-9, abs=1e-12)
        centred = t - t.mean()
        weights = centred / (centred @ centred)
        gamma = np.zeros(t.size)
        known = min(t.size, noise.autocovariance.size)
        gamma[:known] = noise.autocovariance[:known]
        assert error**2 == pytest.approx(weights @ toeplitz(gamma) @ weights, rel=1e-9)


@settings(max_examples=20)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(0, 200), min_size=1, max_size=8))
def test_robust_scales_equal_the_scales_one_by_one(seed, sizes):
    rng = np.random.default_rng(seed)
    rows = [rng.standard_normal(n) * rng.uniform(0.1, 10) for n in sizes]
    np.testing.assert_allclose(robust_scales(rows), [robust_scale(r) for r in rows], rtol=1e-14)


@settings(max_examples=40)
@given(
    seed=st.integers(0, 10_000),
    sizes=st.lists(st.integers(1, 400), min_size=1, max_size=8),
    shared=st.booleans(),
)
def test_row_medians_are_each_rows_median(seed, sizes, shared):
    # Rows of one length (partial sorting) or of many (a full sort): the same medians.
    rng = np.random.default_rng(seed)
    rows = [np.round(rng.standard_normal(sizes[0] if shared else n), 2) for n in sizes]
    real, values = stacked_rows(rows)
    found = row_medians(values, real, np.count_nonzero(real, axis=1))
    assert np.array_equal(found, [np.median(r) for r in rows])


@settings(max_examples=10)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(20, 300), min_size=2, max_size=5))
def test_the_pooled_noise_model_does_not_depend_on_the_order_of_the_stretches(seed, sizes):
    rng = np.random.default_rng(seed)
    stretches = [lfilter([1.0], [1.0, -0.8], rng.standard_normal(n)) for n in sizes]
    forward, backward = noise_model(stretches, 8), noise_model(stretches[::-1], 8)
    assert forward.order == backward.order
    np.testing.assert_allclose(
        forward.autocovariance,
        backward.autocovariance,
        rtol=1e-9,
        atol=1e-12 * forward.autocovariance[0],
    )


def test_burg_pools_the_lag_one_products_within_stretches_only():
    # Two stretches of alternating sign, joined so that the junction would look positively
    # correlated: the order-1 reflection must see only the within-stretch products.
    first, second = np.array([1.0, -1.0] * 10), np.array([-1.0, 1.0] * 10)
    model = noise_model([first, second], 1, 1)
    x = np.concatenate([first - first.mean(), second - second.mean()])
    within = [i for i in range(1, x.size) if i != first.size]
    reflection = (
        -2 * sum(x[i] * x[i - 1] for i in within) / sum(x[i] ** 2 + x[i - 1] ** 2 for i in within)
    )
    assert model.order == 1
    assert model.innovation_variance == pytest.approx((x @ x / x.size) * (1 - reflection**2))


@settings(max_examples=15)
@given(seed=st.integers(0, 10_000), sizes=lengths)
def test_stacked_covariances_are_the_dense_toeplitz_sandwich(seed, sizes):
    # C Γ Cᵀ with Γ built in full, against the frequency-domain sum over lags.
    designs, ys = _noisy_lines(seed, sizes)
    fits = robust_fits(designs, ys)
    noise = noise_model([f.psi for f in fits], 5)
    for fit, covariance in zip(fits, covariances(fits, noise), strict=True):
        n = fit.design.shape[0]
        gamma = np.zeros(n)
        known = min(n, noise.autocovariance.size)
        gamma[:known] = noise.autocovariance[:known]
        q, r = np.linalg.qr(fit.design)
        weighted = q * fit.prior[:, None]
        influence = np.linalg.pinv(q.T @ (weighted * fit.psi_slope[:, None])) @ weighted.T
        middle = influence @ toeplitz(gamma) @ influence.T
        white = noise.innovation_variance * influence @ influence.T
        floor = max(1.0, float(np.max(np.diag(white) / np.diag(middle))))
        back = np.linalg.inv(r)
        np.testing.assert_allclose(covariance, back @ (floor * middle) @ back.T, rtol=1e-9)
