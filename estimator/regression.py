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

The fits of the holds of one recording are computed together: their arrays are
stacked, zero-padded to the longest, so that each step is a few array
operations for all of them (per-fit Python and numpy call overhead, not
arithmetic, is what short fits cost).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.linalg.blas import daxpy, ddot
from scipy.linalg.lapack import dpotrf, dpotrs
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

    def correlation_points(self) -> float:
        """The integrated correlation time in points, S(0) / (2 γ(0)) with S(0) the long-run
        variance: ½ for white noise, ≈ τ / Δt for an AR(1) process of time constant τ."""
        gamma = self.autocovariance
        if gamma.size == 0 or not gamma[0] > 0:
            return 0.5
        return max(0.5, float(gamma[0] + 2 * np.sum(gamma[1:])) / (2 * float(gamma[0])))

    def variance_of_mean(self, count: int) -> float:
        """Variance of the mean of ``count`` consecutive points."""
        lags = np.arange(min(count, self.autocovariance.size))
        gamma = self.autocovariance[: lags.size]
        return float((gamma[0] + 2 * np.sum((1 - lags[1:] / count) * gamma[1:])) / count)

    def variance_of_slope(self, t: np.ndarray) -> float:
        """Variance of the least-squares slope over the consecutive points ``t``: cᵀ Γ c
        with c the slope's weights and Γ the Toeplitz autocovariance matrix (meant for
        short windows: Γ is n × n)."""
        real, (stacked,) = _stacked([t])
        return float(_slope_variances(self, _slope_weights(stacked, real))[0])


def trend_lines(
    windows: Sequence[tuple[np.ndarray, np.ndarray]], noise: NoiseModel
) -> tuple[np.ndarray, np.ndarray]:
    """Slopes of the least-squares lines through one or more short windows (t, y) of
    consecutive points, and their standard errors under ``noise``
    (``NoiseModel.variance_of_slope``), all at once."""
    real, (t, y) = _stacked([w[0] for w in windows], [w[1] for w in windows])
    weights = _slope_weights(t, real)
    means = np.sum(y, axis=1) / np.count_nonzero(real, axis=1)
    slopes = np.sum(weights * (y - means[:, None]), axis=1)
    return slopes, np.sqrt(_slope_variances(noise, weights))


def _slope_weights(t: np.ndarray, real: np.ndarray) -> np.ndarray:
    """The weights c with slope = Σ c(t) y(t) of each zero-padded row of times ``t``."""
    means = np.sum(t, axis=1) / np.count_nonzero(real, axis=1)
    centred = np.where(real, t - means[:, None], 0.0)
    return np.asarray(centred / np.sum(centred**2, axis=1)[:, None])


def _slope_variances(noise: NoiseModel, weights: np.ndarray) -> np.ndarray:
    """cᵀ Γ c for each row c of ``weights`` (zero-padded slope weights), Γ the Toeplitz
    autocovariance matrix of ``noise``."""
    # Σ_l γ(|l|) Σ_t c(t) c(t + l): the quadratic form without building Γ, the sums over t
    # by FFT autocorrelation.
    n = weights.shape[1]
    size = _fft_size(n)
    pairs = np.fft.irfft(np.abs(np.fft.rfft(weights, size)) ** 2, size)[:, :n]
    gamma = _padded(noise.autocovariance, n)
    return np.asarray(2 * (pairs @ gamma) - pairs[:, 0] * gamma[0])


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
        return np.asarray(covariances([self], psi_noise)[0])


def covariances(fits: Sequence[RobustFit], psi_noise: NoiseModel) -> np.ndarray:
    """``RobustFit.covariance`` of each of one or more fits (fits × p × p), all at once: the
    fits are stacked with zero rows of padding, which add nothing to any sum."""
    return quadratic_forms(influence_rows(fits), psi_noise)


def influence_rows(fits: Sequence[RobustFit]) -> np.ndarray:
    """C = A⁻¹ (a x)ᵀ of each fit (fits × p × n, zero-padded): the coefficients move by
    C ψ(e) with the data, A = Σ a ψ'(e) x xᵀ. Orthonormal columns keep it well conditioned."""
    _, (design, prior, psi_slope) = _stacked(
        [f.design for f in fits], [f.prior for f in fits], [f.psi_slope for f in fits]
    )
    q, r = np.linalg.qr(design)
    weighted = q * prior[..., None]
    influence = np.linalg.pinv(_transposed(q) @ (weighted * psi_slope[..., None])) @ _transposed(
        weighted
    )
    result: np.ndarray = np.linalg.inv(r) @ influence
    return result


def quadratic_forms(rows: np.ndarray, noise: NoiseModel) -> np.ndarray:
    """R Γ Rᵀ for each stack R (k × m × n) of weight rows over n consecutive points, Γ the
    Toeplitz autocovariance matrix of ``noise`` (k × m × m): the covariance of the m linear
    functionals R e of the noise e. Never less than the unpredictable part of the noise
    alone would give as white noise (the AR model may credit negative correlation with
    cancelling noise)."""
    return FunctionalBasis.of(rows).forms(noise)


@dataclass(frozen=True)
class FunctionalBasis:
    """Stacks R (k × m × n) of weight rows in an orthonormal basis, R = L Qᵀ, with what
    ``quadratic_forms`` needs of Q that does not depend on the noise (its spectra and Gram
    matrix): the same functionals under several noise models pay for these once."""

    lower: np.ndarray  # L of each stack (k × m × m)
    orthonormal: np.ndarray  # Qᵀ (k × m × n)
    spectra: np.ndarray  # the rows of Qᵀ, Fourier transformed (zero-padded to fft_size)
    gram: np.ndarray  # Qᵀ Q (k × m × m), the identity to round-off
    fft_size: int

    @staticmethod
    def of(rows: np.ndarray) -> FunctionalBasis:
        # In an orthonormal basis of the rows, so that the white-noise floor of ``forms``
        # does not depend on how the functionals are combined.
        q, lower = np.linalg.qr(_transposed(rows))
        orthonormal = _transposed(q)
        size = _fft_size(orthonormal.shape[-1])
        return FunctionalBasis(
            lower=lower,
            orthonormal=orthonormal,
            spectra=np.fft.rfft(orthonormal, size),
            gram=orthonormal @ q,
            fft_size=size,
        )

    def forms(self, noise: NoiseModel) -> np.ndarray:
        """``quadratic_forms`` of the rows under ``noise``."""
        result: np.ndarray = _transposed(self.lower) @ self._orthonormal_forms(noise) @ self.lower
        return result

    def _orthonormal_forms(self, noise: NoiseModel) -> np.ndarray:
        """``quadratic_forms`` of the orthonormal rows Qᵀ."""
        n, size, f = self.orthonormal.shape[-1], self.fft_size, self.spectra
        gamma = _padded(noise.autocovariance, n)
        # Σ_l γ(|l|) Σ_t c_i(t) c_j(t + l), by FFT cross-correlation of the rows, summed over
        # the lags in the frequency domain (Parseval): Σ_k w_k F_i(k) F_j(k)* with w the real
        # spectrum of the lag weights, one product of spectra instead of an inverse FFT per
        # pair of rows.
        weights = np.zeros(size)
        weights[:n] = gamma
        weights[size - n + 1 :] = gamma[1:][::-1]
        spectrum = np.fft.rfft(weights).real / size
        spectrum[1 : size // 2] *= 2  # the half-spectrum stands for the bins ±k
        middle = ((f * spectrum) @ _transposed(np.conj(f))).real
        white = noise.innovation_variance * self.gram
        diagonal = np.diagonal(middle, axis1=1, axis2=2)
        ratio = np.diagonal(white, axis1=1, axis2=2) / np.maximum(diagonal, 1e-300)
        floor = np.maximum(1.0, np.max(ratio, axis=1))
        result: np.ndarray = middle * floor[:, None, None]
        # Rows longer than the known lags of a nearly periodic noise (a pulse aliased by the
        # bins) can meet a truncated autocovariance that is no longer positive definite:
        # there the long-run variance stands for every lag (the long-window limit).
        broken = np.any(diagonal <= 0, axis=1) | ~np.all(np.isfinite(result), axis=(1, 2))
        if np.any(broken):
            long_run = max(float(gamma[0] + 2 * np.sum(gamma[1:])), float(gamma[0]))
            result[broken] = long_run * self.gram[broken]
        return result


def _stacked(*groups: Sequence[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Which entries are real, and each group of arrays (one per fit, lengths along the
    first axis differing between fits) stacked into one, zero-padded at the end."""
    counts = np.array([a.shape[0] for a in groups[0]])
    real = np.arange(counts.max()) < counts[:, None]
    if counts.min() == counts.max():  # one length (the usual case): nothing to pad
        return real, [np.stack(arrays).astype(float, copy=False) for arrays in groups]
    stacked = []
    for arrays in groups:
        padded = np.zeros(real.shape + arrays[0].shape[1:])
        for row, values in zip(padded, arrays, strict=True):
            row[: values.shape[0]] = values
        stacked.append(padded)
    return real, stacked


def _transposed(matrices: np.ndarray) -> np.ndarray:
    """Each matrix of a stack, transposed."""
    return np.swapaxes(matrices, -1, -2)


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

    def correlations(
        x: np.ndarray, y: np.ndarray
    ) -> np.ndarray:  # Σ_t x_i(t) y_j(t + j') for all pairs and lags, lag mod size
        return np.asarray(np.fft.irfft(np.conj(x)[:, None, :] * y[None, :, :], size))

    cu, cv = correlations(fu, fu), correlations(fv, fv)
    lag, m = np.arange(lags)[:, None], np.arange(n)[None, :]
    t = np.arange(n)[None, :]

    def diagonals(
        rows: np.ndarray,
    ) -> np.ndarray:  # d(l, j) = Σ_{t in rows(l)} P(t, t + j), lag j mod size
        masked = np.fft.rfft(u.T[None, :, :] * rows[:, None, :], size)
        return np.asarray(np.fft.irfft(np.sum(np.conj(masked) * fv[None], axis=1), size))

    # Row t of PΓ pairs with t + l < n; row t + l of ΓPᵀ with t ≥ 0.
    first, second = diagonals(t < n - lag), diagonals(t >= lag)

    def at(d: np.ndarray, j: np.ndarray) -> np.ndarray:
        return np.take_along_axis(d, j % size, axis=1)

    kernel = (
        at(first, lag - m)
        + at(first, lag + m)
        + at(second, -lag - m)
        + at(second, m - lag)
        - np.einsum("ijl,ijm->lm", cu[:, :, :lags], cv[:, :, :n] + cv[:, :, (-m[0]) % size])
    )
    kernel[:, 0] /= 2  # Γ's main diagonal is one diagonal, not a pair
    return np.asarray(kernel)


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
    # Fits of one protocol share their length and so their (cached) kernel: pool each
    # distinct kernel once, weighted by how many fits it serves.
    for kernel, uses in _distinct(kernels):
        known = min(kernel.shape[1], count)
        pooled[:, :known] += uses * kernel[:lags, :known]
        pairs += uses * np.maximum(kernel.shape[1] - np.arange(lags), 0)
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


def _distinct(arrays: Sequence[np.ndarray]) -> list[tuple[np.ndarray, int]]:
    """Each distinct array object of ``arrays`` once, with how often it occurs."""
    counts: dict[int, list[Any]] = {}
    for array in arrays:
        counts.setdefault(id(array), [array, 0])[1] += 1
    return [(array, uses) for array, uses in counts.values()]


def _extended(polynomial: np.ndarray, variance: float, head: np.ndarray, count: int) -> NoiseModel:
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
    """The median of finite values, by partial sorting (``_lowest_median``: np.median costs
    several times more on the short arrays the fits see, many times per recording)."""
    return _lowest_median(values, values.size)


def _lowest_median(values: np.ndarray, count: int) -> float:
    """The median of the ``count`` lowest of ``values`` (1-d): ``_lowest_medians`` of one
    row, without the cost of the row form (twice this on short arrays)."""
    half = count // 2
    ordered = np.partition(values, half)
    if count % 2:
        return float(ordered[half])
    return 0.5 * (float(np.max(ordered[:half])) + float(ordered[half]))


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
    (fit,) = robust_fits(
        [design], [y], tapers=None if taper is None else [taper], min_scale=min_scale
    )
    return fit


def robust_fits(
    designs: Sequence[np.ndarray],
    ys: Sequence[np.ndarray],
    *,
    tapers: Sequence[np.ndarray] | None = None,
    min_scale: float = 0.0,
) -> list[RobustFit]:
    """``robust_fit`` of each of one or more (design, y, taper), all at once: the fits are
    stacked into one padded problem (zero prior weight on the padding), so that every IRLS
    step costs a few array operations for all of them; each fit stops iterating on its own
    criterion."""
    if tapers is None:
        tapers = [np.ones_like(y) for y in ys]
    real, (design, y, prior) = _stacked(designs, ys, tapers)
    counts = np.count_nonzero(real, axis=1)
    # The design's columns as rows (fits × p × n, contiguous): weighting them and the
    # products with them cost a fraction of what the points-major layout does.
    columns = np.ascontiguousarray(_transposed(design))

    def scales(beta: np.ndarray) -> np.ndarray:  # the residuals' robust scales, ≥ min_scale
        found = row_robust_scales(y - _fitted(columns, beta), real, counts)
        return np.asarray(np.maximum(found, min_scale))

    def stage(
        beta: np.ndarray,
        scale: np.ndarray,
        weight: Callable[[np.ndarray, np.ndarray], np.ndarray],
        c: float,
        tolerance: float,
    ) -> np.ndarray:  # IRLS for the fits with a positive scale
        positive = scale > 0
        limit = np.where(positive, c * scale, 1.0)[:, None]  # 1.0: a placeholder, never used
        return _irls(
            columns, y, beta, lambda r: prior * weight(r, limit), tolerance * scale, positive
        )

    beta = _weighted_lstsq(columns, y, prior)
    scale = scales(beta)
    beta = stage(beta, scale, _huber, HUBER_C, START)
    scale = np.where(scale > 0, scales(beta), scale)
    beta = stage(beta, scale, _biweight, TUKEY_C, FINISH)
    residuals = y - _fitted(columns, beta)
    c = np.where(scale > 0, TUKEY_C * scale, 1.0)[:, None]
    exact = (scale <= 0)[:, None]  # an exact fit: least squares
    weights = np.where(exact, 1.0, _biweight(residuals, c))
    slopes = np.where(exact, 1.0, _biweight_derivative(residuals, c))
    outlying = ~(weights > 0)
    psi, kept_residuals = weights * residuals, np.where(outlying, 0.0, residuals)
    rejected = np.count_nonzero(outlying, axis=1)
    return [
        RobustFit(
            coefficients=beta[i],
            scale=float(scale[i]),
            rejected=int(rejected[i]),
            design=designs[i],
            prior=prior[i, :n],
            psi=psi[i, :n],
            psi_slope=slopes[i, :n],
            kept_residuals=kept_residuals[i, :n],
            residuals=residuals[i, :n],
            outlying=outlying[i, :n],
        )
        for i, n in enumerate(counts)
    ]


def stacked_rows(rows: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Which entries are real, and the 1-d ``rows`` stacked into one array, zero-padded at
    the end (for ``row_medians`` and ``row_robust_scales``)."""
    real, (values,) = _stacked(rows)
    return real, values


def robust_scales(rows: Sequence[np.ndarray]) -> np.ndarray:
    """``robust_scale`` of each of several arrays, all at once."""
    scales = np.zeros(len(rows))
    filled = [i for i, row in enumerate(rows) if row.size]
    if filled:
        real, values = stacked_rows([rows[i] for i in filled])
        scales[filled] = row_robust_scales(values, real, np.count_nonzero(real, axis=1))
    return scales


def row_robust_scales(residuals: np.ndarray, real: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``robust_scale`` of each row's first ``counts`` values (``real`` marks them)."""
    centred = np.abs(residuals - row_medians(residuals, real, counts)[:, None])
    return np.asarray(MAD_TO_SIGMA * row_medians(centred, real, counts))


def row_medians(values: np.ndarray, real: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The median of each row's real values (padding sorts last, as +inf), by partial
    sorting (``_lowest_medians``): rows of one length (the usual case: holds of one
    protocol) all at once, rows of several lengths (a few dozen at most: holds, quiet
    stretches) each on its own; a full sort where a row has no real value."""
    padded = np.where(real, values, np.inf)
    n = int(counts.max()) if counts.size else 0
    if n >= 1 and counts.min() == n:
        return _lowest_medians(padded, n)
    if counts.size and counts.min() >= 1:
        return np.array(
            [_lowest_median(row, count) for row, count in zip(padded, counts.tolist(), strict=True)]
        )
    ordered = np.sort(padded, axis=1)
    rows = np.arange(counts.size)
    return np.asarray(0.5 * (ordered[rows, (counts - 1) // 2] + ordered[rows, counts // 2]))


def _lowest_medians(rows: np.ndarray, count: int) -> np.ndarray:
    """The median of the ``count`` lowest values of each row, by partial sorting about the
    upper middle alone: the lower middle of an even count is the largest value below it
    (numpy's partial sort about two positions at once costs several times more)."""
    half = count // 2
    ordered = np.partition(rows, half, axis=1)
    upper = ordered[:, half]
    lower = upper if count % 2 else np.max(ordered[:, :half], axis=1)
    return np.asarray(0.5 * (lower + upper))


def running_medians(values: np.ndarray, size: int) -> np.ndarray:
    """The median of each ``size`` (odd) consecutive values centred on each one, along the
    last axis, the ends extended by their nearest value: ``scipy.ndimage.median_filter``
    with ``mode="nearest"``, the same numbers (an odd window's median is one of its
    values), by partial sorting of a sliding view (several times faster on the short
    windows the analysis uses)."""
    half = size // 2
    padded = np.pad(values, [(0, 0)] * (values.ndim - 1) + [(half, half)], mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, size, axis=-1)
    return np.asarray(np.partition(windows, half, axis=-1)[..., half])


def noise_model(segments: Sequence[np.ndarray], max_order: int, min_order: int = 0) -> NoiseModel:
    """The BIC-best AR(p) model, ``min_order`` ≤ p ≤ ``max_order``, of one or more stretches
    of the same stationary process, fitted by Burg's method over all of them at once (less
    biased than Yule–Walker for strongly correlated wander, and always stationary)."""
    parts = [s for s in segments if s.size > 1]
    if not parts:
        return NoiseModel(np.zeros(1), 0.0)
    # One column per stretch, one row per position in it (zero-padded at the end): at order
    # k the points of rows k and below pair with their predecessors, one row up. Padding
    # must add nothing: forward errors are kept zero there, and the predecessors of padding
    # are left out of the backward sum. Each stretch's mean is taken out of its real
    # points, all stretches at once.
    real, (stacked,) = _stacked(parts)
    counts = np.array([p.size for p in parts])
    stacked -= np.where(real, (np.sum(stacked, axis=1) / counts)[:, None], 0.0)
    n = int(counts.sum())
    # Stretches of one length (the usual case) leave no padding to keep out of the sums.
    inside = None if real.all() else real.T.astype(float)
    order = int(max(0, min(max_order, int(counts.min()) // POINTS_PER_AR_TERM)))
    lowest = min(min_order, order)
    variance = float(np.vdot(stacked, stacked) / n)
    best = (n * math.log(max(variance, 1e-300)) if lowest == 0 else math.inf, 0, variance)
    forward = np.ascontiguousarray(stacked.T)
    if inside is None:
        reflections, variances = _burg(forward, order, variance)
    else:
        reflections, variances = _padded_burg(forward, inside, order, variance)
    for k, after in enumerate(variances, start=1):
        bic = n * math.log(max(after, 1e-300)) + k * math.log(n)
        if k >= lowest and bic < best[0]:
            best = (bic, k, after)
    _, chosen, variance = best
    return _ar_model(_step_up(reflections[:chosen]), variance, int(counts.max()))


def _padded_burg(
    forward: np.ndarray, inside: np.ndarray, order: int, variance: float
) -> tuple[list[float], list[float]]:
    """``_burg`` for stretches of several lengths, zero-padded at the end (``inside``: 1 on
    real points, 0 on padding): the padding's forward errors are kept zero, and its
    predecessors are left out of the backward sum."""
    # The updated backward errors go to a spare buffer, swapped in after each order, so that
    # the forward errors can be updated in place from the old ones (no copies).
    backward, spare = forward.copy(), np.empty_like(forward)
    reflections, variances = [], []
    for k in range(1, order + 1):
        f, b = forward[k:], backward[k - 1 : -1]  # b: the predecessor's backward error
        energy = np.vdot(f, f) + np.vdot(b * inside[k:], b)
        reflection = -2 * float(np.vdot(f, b)) / max(float(energy), 1e-300)
        variance *= 1 - reflection**2
        reflections.append(reflection)
        variances.append(variance)
        np.multiply(f, reflection, out=spare[k:])
        spare[k:] += b
        f += reflection * b
        f *= inside[k:]
        backward, spare = spare, backward
    return reflections, variances


def _burg(forward: np.ndarray, order: int, variance: float) -> tuple[list[float], list[float]]:
    """Burg's reflection coefficients of orders 1..``order`` and the innovation variance
    after each, for stretches of one length (``forward``: positions × stretches, C order,
    overwritten). The same recursion as ``noise_model``'s, on flat views with BLAS updates
    in place: no temporaries. (The denominator is summed at every order: carried from one
    order to the next by Burg's identity it cancels to nothing on a noise-free curve.)"""
    rows, width = forward.shape
    fwd = forward.ravel()
    bwd, spare = fwd.copy(), np.empty_like(fwd)
    last = (rows - 1) * width
    reflections, variances = [], []
    for k in range(1, order + 1):
        low = k * width
        f, b = fwd[low:], bwd[low - width : last]  # b: the predecessor's backward error
        energy = float(ddot(f, f) + ddot(b, b))
        reflection = -2.0 * float(ddot(f, b)) / max(energy, 1e-300)
        variance *= 1.0 - reflection**2
        reflections.append(reflection)
        variances.append(variance)
        updated = spare[low:]
        updated[:] = b
        daxpy(f, updated, a=reflection)  # b + r f, from the forward errors before theirs
        daxpy(b, f, a=reflection)  # f + r b, in place
        bwd, spare = spare, bwd
    return reflections, variances


def _step_up(reflections: Sequence[float]) -> np.ndarray:
    """The AR polynomial 1 + a_1 z⁻¹ + … with the given reflection coefficients (the
    Levinson step-up recursion a ← [a, 0] + r [a, 0] reversed), in plain floats: for the
    chosen order only, where building it at every order of the search cost numpy calls."""
    polynomial = [1.0]
    for reflection in reflections:
        extended = [*polynomial, 0.0]
        polynomial = [a + reflection * b for a, b in zip(extended, extended[::-1], strict=True)]
    return np.array(polynomial)


def _ar_model(polynomial: np.ndarray, variance: float, count: int) -> NoiseModel:
    """γ(0..count−1) of the AR(p) process A(z) x = ε with Var ε = ``variance``: γ(0..p)
    from the Yule–Walker equations read the other way, Σ_j a_j γ(|k − j|) = σ² δ_k0 for
    k = 0..p (a linear system in γ), then the AR recursion for the later lags
    (``_extended``). Exact, where summing the impulse response of 1/A(z) truncates it."""
    p = polynomial.size - 1
    if p == 0:
        return NoiseModel(np.eye(1, count).ravel() * variance, variance, 0)
    rows, lags = _yule_walker_index(p + 1)
    matrix = np.bincount(rows, weights=polynomial[lags], minlength=(p + 1) ** 2)
    try:
        head = np.linalg.solve(matrix.reshape(p + 1, p + 1), np.eye(p + 1, 1)[:, 0] * variance)
    except np.linalg.LinAlgError:
        head = np.zeros(0)
    if head.size and head[0] > 0 and np.all(np.isfinite(head)):
        return _extended(polynomial, variance, head, count)
    # A polynomial on the edge of stationarity (a reflection of ±1: a noise-free sinusoid,
    # say) has no autocovariance: the impulse response, cut where it is long enough,
    # stands for it.
    return _impulse_model(polynomial, variance, count)


def _impulse_model(polynomial: np.ndarray, variance: float, count: int) -> NoiseModel:
    """γ(l) = σ² Σ_j h_j h_{j+l} over the impulse response h of 1/A(z), cut at
    IMPULSE_FACTOR times the lags kept."""
    length = IMPULSE_FACTOR * (count + 1)
    impulse = lfilter([1.0], polynomial, np.eye(1, length).ravel())
    # Room for the lags kept, not for all of the impulse's own: the circular correlation
    # then equals the linear one at lags below ``count``.
    size = 1 << int(np.ceil(np.log2(length + count)))
    spectrum = np.fft.rfft(impulse, size)
    gamma = variance * np.fft.irfft(np.abs(spectrum) ** 2, size)[:count]
    return NoiseModel(gamma, variance, polynomial.size - 1)


@lru_cache(maxsize=64)
def _yule_walker_index(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Where a_j goes in the matrix of ``_ar_model``'s system (flat index of row k, column
    |k − j|) and which j it is, for every (k, j)."""
    k, j = np.indices((size, size))
    flat, which = k * size + np.abs(k - j), j
    flat.setflags(write=False)
    which.setflags(write=False)
    return flat.ravel(), which.ravel()


def _levinson(gamma: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The AR(p) polynomial a and innovation variance σ² whose autocovariances are γ(0..p):
    the Yule–Walker equations Γ a = σ² e₀ with Γ = toeplitz(γ), a₀ = 1; None when they are
    no stationary process's. Γ is positive definite exactly when every Levinson–Durbin
    reflection lies inside (−1, 1): one Cholesky factorisation (which fails otherwise)
    and one solve with it replace that recursion's Python loop (the same numbers to
    round-off), by LAPACK directly: the small system costs less than the wrappers."""
    if not gamma[0] > 0:
        return None
    factor, failed = dpotrf(gamma[_toeplitz_index(gamma.size)], lower=1, clean=0)
    if failed:
        return None
    first, _ = dpotrs(factor, np.eye(gamma.size, 1)[:, 0], lower=1)  # Γ⁻¹ e₀ = a / σ²
    return first / first[0], 1.0 / float(first[0])


@lru_cache(maxsize=64)
def _toeplitz_index(size: int) -> np.ndarray:
    """|i − j| for a size × size Toeplitz matrix (read-only: shared between calls)."""
    lags = np.arange(size)
    index: np.ndarray = np.abs(lags[:, None] - lags[None, :])
    index.setflags(write=False)
    return index


def _irls(
    columns: np.ndarray,
    y: np.ndarray,
    beta: np.ndarray,
    weight_of: Callable[[np.ndarray], np.ndarray],
    tolerance: np.ndarray,
    active: np.ndarray,
) -> np.ndarray:
    """Reweight each stacked fit marked ``active`` until none of its fitted values moves by
    more than its ``tolerance`` (``columns``: each fit's design transposed, p × n)."""
    active = active.copy()
    for _ in range(MAX_ITERATIONS):
        if not active.any():
            break
        weights = weight_of(y - _fitted(columns, beta))
        active &= np.count_nonzero(weights, axis=1) >= columns.shape[1] + 1
        if not active.any():
            break
        updated = beta.copy()
        rows: slice | np.ndarray = slice(None) if active.all() else active  # no row copies
        updated[rows] = _weighted_lstsq(columns[rows], y[rows], weights[rows])
        moved = np.max(np.abs(_fitted(columns, updated - beta)), axis=1)
        beta = updated
        active &= moved > tolerance
    return beta


def _weighted_lstsq(columns: np.ndarray, y: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted least squares of each stacked fit by the normal equations (a handful of
    well-scaled columns; ``columns``: each fit's design transposed, p × n)."""
    weighted = columns * weights[:, None, :]
    solved = np.linalg.solve(weighted @ _transposed(columns), weighted @ y[..., None])
    return np.asarray(solved[..., 0])


def _fitted(columns: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """design @ β of each stacked fit (``columns``: the design transposed)."""
    return np.asarray((beta[:, None, :] @ columns)[:, 0])


def _huber(residuals: np.ndarray, c: np.ndarray) -> np.ndarray:
    magnitude = np.abs(residuals)
    return np.where(magnitude <= c, 1.0, c / np.maximum(magnitude, c))


def _biweight(residuals: np.ndarray, c: np.ndarray) -> np.ndarray:
    u = residuals / c
    return np.where(np.abs(u) < 1, (1 - u**2) ** 2, 0.0)


def _biweight_derivative(residuals: np.ndarray, c: np.ndarray) -> np.ndarray:
    """ψ'(e) of the biweight ψ(e) = e (1 − (e/c)²)²."""
    u2 = (residuals / c) ** 2
    return np.where(u2 < 1, (1 - u2) * (1 - 5 * u2), 0.0)
