"""Robust linear regression with a standard error honest about correlated residuals.

The circumference residuals around a creep line are not white: the arterial
pulse, gauge wander and motion correlate neighbouring samples. The fit is an
M-estimator (Huber start, Tukey biweight finish) by iteratively reweighted
least squares. Its covariance is the M-estimator sandwich evaluated exactly
under an autoregressive model of the residuals (Burg, order by BIC), which
can be pooled over several fits of the same gauge: an AR model follows both
the nearly periodic pulse and the slow wander, where Bartlett-kernel
(Newey–West) estimates on detrended residuals proved strongly biased low for
the lags that slow wander needs, and blind to the leakage of the pulse into a
finite window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

HUBER_C = 1.345
TUKEY_C = 4.685
MAD_TO_SIGMA = 1.4826
MAX_ITERATIONS = 50
# IRLS stops when no fitted value moves by more than this share of the residual scale: the
# Huber stage only has to give the biweight a good start; the biweight finishes far below
# anything the data can resolve.
START = 5e-2
FINISH = 1e-4
POINTS_PER_AR_TERM = 5
IMPULSE_FACTOR = 4  # impulse response length, in multiples of the longest series
RESTORE_ITERATIONS = 30
RESTORE_TOLERANCE = 1e-3  # of γ(0): far below what the noise model itself can resolve


@dataclass(frozen=True)
class NoiseModel:
    """A stationary residual process: autocovariances γ(0), γ(1), … and the variance of
    its unpredictable (innovation) part."""

    autocovariance: np.ndarray
    innovation_variance: float
    order: int = 0

    def variance_of_mean(self, count: int) -> float:
        """Variance of the mean of ``count`` consecutive points."""
        lags = np.arange(min(count, self.autocovariance.size))
        gamma = self.autocovariance[: lags.size]
        return float((gamma[0] + 2 * np.sum((1 - lags[1:] / count) * gamma[1:])) / count)

    def variance_of_slope(self, t: np.ndarray) -> float:
        """Variance of the least-squares slope over the consecutive points ``t``: cᵀ Γ c
        with c the slope's weights and Γ the Toeplitz autocovariance matrix (meant for
        short windows: Γ is n × n)."""
        centred = t - t.mean()
        weights = centred / (centred @ centred)
        # Σ_l γ(|l|) Σ_t c(t) c(t + l): the quadratic form without building Γ.
        pairs = np.correlate(weights, weights, "full")[t.size - 1 :]
        gamma = _padded(self.autocovariance, t.size)
        return float(2 * (pairs @ gamma) - pairs[0] * gamma[0])


@dataclass(frozen=True)
class RobustFit:
    """Coefficients, the robust residual scale, the number of points the biweight rejected
    outright (weight zero) and which they are, the residuals, and what the covariance needs:
    ψ(e), ψ'(e), the prior weights, and the residuals with rejected points set to zero."""

    coefficients: np.ndarray
    scale: float
    rejected: int
    design: np.ndarray
    prior: np.ndarray
    psi: np.ndarray
    psi_slope: np.ndarray
    kept_residuals: np.ndarray
    residuals: np.ndarray
    outlying: np.ndarray

    def covariance(self, psi_noise: NoiseModel) -> np.ndarray:
        """C Γ Cᵀ with C = A⁻¹ (a x)ᵀ, A = Σ a ψ'(e) x xᵀ and Γ the autocovariance matrix of
        ψ under ``psi_noise``, so that correlated noise and a periodic pulse are both
        accounted for (the noise the line absorbed from the residuals is given back to the
        model by ``restore_absorbed``). Orthonormal columns keep it well conditioned."""
        n = self.design.shape[0]
        q, r = np.linalg.qr(self.design)
        weighted = q * self.prior[:, None]
        influence = np.linalg.pinv(q.T @ (weighted * self.psi_slope[:, None])) @ weighted.T
        gamma = _padded(psi_noise.autocovariance, n)
        # Σ_l γ(|l|) Σ_t c_i(t) c_j(t + l), by FFT cross-correlation of the influence rows.
        size = _fft_size(n)
        f = np.fft.rfft(influence, size)
        lags = np.fft.irfft(f[:, None, :] * np.conj(f[None, :, :]), size)
        weights = np.zeros(size)
        weights[:n] = gamma
        weights[size - n + 1 :] = gamma[1:][::-1]
        middle = lags @ weights
        # The AR model may credit negative correlation with cancelling noise; never let it
        # claim less than the unpredictable part alone would give as white noise.
        white = psi_noise.innovation_variance * (influence @ influence.T)
        floor = float(np.max(np.diag(white) / np.maximum(np.diag(middle), 1e-300)))
        back = np.linalg.inv(r)
        return back @ (middle * max(1.0, floor)) @ back.T


def line_absorption(prior: np.ndarray, lags: int) -> np.ndarray:
    """The kernel K (lags × n) with which a straight line, fitted with prior weights a to n
    evenly spaced points, takes noise out of its residuals: the residuals r = (I − P) e,
    P = q (qᵀ A q)⁻¹ qᵀ A, lack Σ_t (PΓ + ΓPᵀ − PΓPᵀ)_{t,t+l} = Σ_m K(l, m) γ(m) of the
    lag-l autocovariance summed over t (m = 0..n−1). P = U V has rank 2, so every term is
    a product of cross-correlations of the columns of U and V, found by FFT."""
    n = prior.size
    u, _ = np.linalg.qr(np.column_stack([np.ones(n), np.arange(n) - 0.5 * (n - 1)]))
    v = np.linalg.solve(u.T @ (u * prior[:, None]), (u * prior[:, None]).T)
    size = _fft_size(n + lags)  # room for lag l + m without wrap-around
    fu, fv = np.fft.rfft(u.T, size), np.fft.rfft(v, size)

    def correlations(x, y):  # Σ_t x_i(t) y_j(t + j') for all pairs and lags, lag mod size
        return np.fft.irfft(np.conj(x)[:, None, :] * y[None, :, :], size)

    cu, cv = correlations(fu, fu), correlations(fv, fv)
    lag, m = np.arange(lags)[:, None], np.arange(n)[None, :]
    t = np.arange(n)[None, :]

    def diagonals(rows):  # d(l, j) = Σ_{t in rows(l)} P(t, t + j), lag j mod size
        masked = np.fft.rfft(u.T[None, :, :] * rows[:, None, :], size)
        return np.fft.irfft(np.sum(np.conj(masked) * fv[None], axis=1), size)

    # Row t of PΓ pairs with t + l < n; row t + l of ΓPᵀ with t ≥ 0.
    first, second = diagonals(t < n - lag), diagonals(t >= lag)

    def at(d, j):
        return np.take_along_axis(d, j % size, axis=1)

    kernel = (
        at(first, lag - m)
        + at(first, lag + m)
        + at(second, -lag - m)
        + at(second, m - lag)
        - np.einsum("ijl,ijm->lm", cu[:, :, :lags], cv[:, :, :n] + cv[:, :, (-m[0]) % size])
    )
    kernel[:, 0] /= 2  # Γ's main diagonal is one diagonal, not a pair
    return kernel


def restore_absorbed(model: NoiseModel, kernels: Sequence[np.ndarray]) -> NoiseModel:
    """``model``, fitted to the residuals of line fits with absorption ``kernels``
    (``line_absorption``), with the noise the lines took up given back.

    Residuals lack the part of the noise the line absorbed, mostly its slow part: their
    lag-l autocovariance is low by b(γ)(l) = Σ_fits Σ_m K(l, m) γ(m) / Σ_fits (n − l). The
    AR model inherits that bias through its first p + 1 autocovariances and, extrapolating
    them, makes the long-run variance that a slope's standard error sums far too small in
    short windows of correlated noise (the white-noise special case is the familiar
    n / (n − p)). The AR(p) model whose autocovariances less b equal the measured ones is
    found by fixed-point iteration (a line absorbs a small share of the noise, so the map
    contracts); should a step leave the stationary models, the last one is kept.
    """
    lags = model.order + 1
    measured = model.autocovariance[:lags]
    kernels = [k for k in kernels if k.shape[0] >= lags and k.shape[1] > 2]
    if not kernels or not measured[0] > 0:
        return model
    count = model.autocovariance.size
    pooled, pairs = np.zeros((lags, count)), np.zeros(lags)
    for kernel in kernels:
        known = min(kernel.shape[1], count)
        pooled[:, :known] += kernel[:lags, :known]
        pairs += np.maximum(kernel.shape[1] - np.arange(lags), 0)
    pooled /= np.maximum(pairs, 1)[:, None]
    current = model
    for _ in range(RESTORE_ITERATIONS):
        target = measured + pooled @ current.autocovariance
        fitted = _levinson(target)
        if fitted is None:
            break
        step = np.max(np.abs(target - current.autocovariance[:lags]))
        current = _extended(*fitted, target, count)
        if step <= RESTORE_TOLERANCE * target[0]:
            break
    return current


def _extended(polynomial: np.ndarray, variance: float, head: np.ndarray, count: int):
    """The AR model with autocovariances ``head`` = γ(0..p), extended to count lags by the
    AR recursion γ(l) = −Σ_j a_j γ(l − j)."""
    p = head.size - 1
    gamma = np.zeros(count)
    gamma[: min(count, p + 1)] = head[:count]
    if count > p + 1 and p > 0:
        # The filter's state after the outputs γ(p), γ(p − 1), …, γ(1) (what lfiltic gives).
        state = -np.correlate(polynomial[1:], head[:0:-1], "full")[p - 1 :]
        gamma[p + 1 :] = lfilter([1.0], polynomial, np.zeros(count - p - 1), zi=state)[0]
    return NoiseModel(gamma, variance, p)


def _padded(gamma: np.ndarray, n: int) -> np.ndarray:
    """γ(0..n−1), zero beyond what is known."""
    padded = np.zeros(n)
    known = min(n, gamma.size)
    padded[:known] = gamma[:known]
    return padded


def _fft_size(n: int) -> int:
    """A power of two with room for all lags of n points without wrap-around."""
    return 1 << int(np.ceil(np.log2(2 * n)))


def median(values: np.ndarray) -> float:
    """The median of finite values, by partial sorting (np.median costs several times more
    on the short arrays the fits see, many times per recording)."""
    half = values.size // 2
    if values.size % 2:
        return float(np.partition(values, half)[half])
    lower, upper = np.partition(values, (half - 1, half))[half - 1 : half + 1]
    return 0.5 * float(lower + upper)


def robust_scale(residuals: np.ndarray) -> float:
    """Normalised median absolute deviation: σ for Gaussian residuals."""
    if residuals.size == 0:
        return 0.0
    return MAD_TO_SIGMA * median(np.abs(residuals - median(residuals)))


def robust_fit(
    design: np.ndarray,
    y: np.ndarray,
    *,
    taper: np.ndarray | None = None,
    min_scale: float = 0.0,
) -> RobustFit:
    """Fit y ≈ design @ β robustly. ``taper`` (prior weights, e.g. a Tukey window) lets the
    fit fade in and out at the ends, so that a periodic residual such as the pulse leaks
    far less into the coefficients than with a hard-edged window. ``min_scale`` is the
    resolution below which residuals are never called outliers (a noise-free curve is not
    all outliers)."""
    prior = np.ones_like(y) if taper is None else taper
    beta = _weighted_lstsq(design, y, prior)
    scale = max(robust_scale(y - design @ beta), min_scale)
    if scale > 0:
        beta = _irls(design, y, beta, lambda r: prior * _huber(r, HUBER_C * scale), START * scale)
        scale = max(robust_scale(y - design @ beta), min_scale)
    residuals = y - design @ beta
    if scale > 0:
        beta = _irls(
            design, y, beta, lambda r: prior * _biweight(r, TUKEY_C * scale), FINISH * scale
        )
        residuals = y - design @ beta
        weights = _biweight(residuals, TUKEY_C * scale)
        slopes = _biweight_derivative(residuals, TUKEY_C * scale)
    else:  # an exact fit: least squares
        weights = slopes = np.ones_like(y)
    kept = weights > 0
    return RobustFit(
        coefficients=beta,
        scale=scale,
        rejected=int(np.count_nonzero(~kept)),
        design=design,
        prior=prior,
        psi=weights * residuals,
        psi_slope=slopes,
        kept_residuals=np.where(kept, residuals, 0.0),
        residuals=residuals,
        outlying=~kept,
    )


def noise_model(segments: Sequence[np.ndarray], max_order: int, min_order: int = 0) -> NoiseModel:
    """The BIC-best AR(p) model, ``min_order`` ≤ p ≤ ``max_order``, of one or more stretches
    of the same stationary process, fitted by Burg's method over all of them at once (less
    biased than Yule–Walker for strongly correlated wander, and always stationary)."""
    parts = [s - np.mean(s) for s in segments if s.size > 1]
    if not parts:
        return NoiseModel(np.zeros(1), 0.0)
    x = np.concatenate(parts)
    n = x.size
    # Position of each point inside its stretch: at order k only points ≥ k into their
    # stretch pair with a predecessor of the same stretch.
    position = np.concatenate([np.arange(p.size) for p in parts])
    order = int(max(0, min(max_order, min(p.size for p in parts) // POINTS_PER_AR_TERM)))
    lowest = min(min_order, order)
    polynomial = np.ones(1)
    variance = float(x @ x / n)
    best = (n * math.log(max(variance, 1e-300)) if lowest == 0 else math.inf, polynomial, variance)
    forward, backward = x.copy(), x.copy()
    for k in range(1, order + 1):
        valid = np.flatnonzero(position >= k)
        f, b = forward[valid], backward[valid - 1]  # b: the predecessor's backward error
        reflection = -2 * float(f @ b) / max(float(f @ f + b @ b), 1e-300)
        extended = np.append(polynomial, 0.0)
        polynomial = extended + reflection * extended[::-1]
        variance *= 1 - reflection**2
        forward[valid], backward[valid] = f + reflection * b, b + reflection * f
        bic = n * math.log(max(variance, 1e-300)) + k * math.log(n)
        if k >= lowest and bic < best[0]:
            best = (bic, polynomial, variance)
    _, polynomial, variance = best
    return _ar_model(polynomial, variance, max(p.size for p in parts))


def _ar_model(polynomial: np.ndarray, variance: float, count: int) -> NoiseModel:
    """γ(0..count−1) of the AR process A(z) x = ε with Var ε = ``variance``:
    γ(l) = σ² Σ_j h_j h_{j+l} over the impulse response h of 1/A(z), long enough to decay."""
    length = IMPULSE_FACTOR * (count + 1)
    impulse = lfilter([1.0], polynomial, np.eye(1, length).ravel())
    size = _fft_size(length)
    spectrum = np.fft.rfft(impulse, size)
    gamma = variance * np.fft.irfft(np.abs(spectrum) ** 2, size)[:count]
    return NoiseModel(gamma, variance, polynomial.size - 1)


def _levinson(gamma: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The AR(p) polynomial and innovation variance whose autocovariances are γ(0..p)
    (Levinson–Durbin); None when they are no stationary process's."""
    polynomial, variance = np.ones(1), float(gamma[0])
    if not variance > 0:
        return None
    for k in range(1, gamma.size):
        reflection = -float(polynomial @ gamma[k:0:-1]) / variance
        if abs(reflection) >= 1:
            return None
        extended = np.concatenate([polynomial, [0.0]])
        polynomial = extended + reflection * extended[::-1]
        variance *= 1 - reflection**2
    return polynomial, variance


def _irls(design, y, beta, weight_of, tolerance):
    """Reweight until no fitted value moves by more than ``tolerance``."""
    for _ in range(MAX_ITERATIONS):
        weights = weight_of(y - design @ beta)
        if np.count_nonzero(weights) < design.shape[1] + 1:
            break
        updated = _weighted_lstsq(design, y, weights)
        moved = float(np.max(np.abs(design @ (updated - beta))))
        beta = updated
        if moved <= tolerance:
            break
    return beta


def _weighted_lstsq(design, y, weights):
    """Weighted least squares by the normal equations (a handful of well-scaled columns)."""
    weighted = design * weights[:, None]
    return np.linalg.solve(weighted.T @ design, weighted.T @ y)


def _huber(residuals, c):
    magnitude = np.abs(residuals)
    return np.where(magnitude <= c, 1.0, c / np.maximum(magnitude, c))


def _biweight(residuals, c):
    u = residuals / c
    return np.where(np.abs(u) < 1, (1 - u**2) ** 2, 0.0)


def _biweight_derivative(residuals, c):
    """ψ'(e) of the biweight ψ(e) = e (1 − (e/c)²)²."""
    u2 = (residuals / c) ** 2
    return np.where(u2 < 1, (1 - u2) * (1 - 5 * u2), 0.0)
