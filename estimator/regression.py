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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import toeplitz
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


@dataclass(frozen=True)
class NoiseModel:
    """A stationary residual process: autocovariances γ(0), γ(1), … and the variance of
    its unpredictable (innovation) part."""

    autocovariance: np.ndarray
    innovation_variance: float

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
        gamma = np.zeros(t.size)
        known = min(t.size, self.autocovariance.size)
        gamma[:known] = self.autocovariance[:known]
        return float(weights @ toeplitz(gamma) @ weights)


@dataclass(frozen=True)
class RobustFit:
    """Coefficients, the robust residual scale, the number of points the biweight rejected
    outright (weight zero), and what the covariance needs: ψ(e), ψ'(e), the prior weights,
    and the residuals with rejected points set to zero."""

    coefficients: np.ndarray
    scale: float
    rejected: int
    design: np.ndarray
    prior: np.ndarray
    psi: np.ndarray
    psi_slope: np.ndarray
    kept_residuals: np.ndarray

    def covariance(self, psi_noise: NoiseModel) -> np.ndarray:
        """C Γ Cᵀ with C = A⁻¹ (a x)ᵀ, A = Σ a ψ'(e) x xᵀ and Γ the autocovariance matrix of
        ψ under ``psi_noise``, so that correlated noise and a periodic pulse are both
        accounted for; scaled by n/(n − p). Orthonormal columns keep it well conditioned."""
        n, p = self.design.shape
        q, r = np.linalg.qr(self.design)
        weighted = q * self.prior[:, None]
        influence = np.linalg.pinv(q.T @ (weighted * self.psi_slope[:, None])) @ weighted.T
        gamma = np.zeros(n)
        known = min(n, psi_noise.autocovariance.size)
        gamma[:known] = psi_noise.autocovariance[:known]
        # Σ_l γ(|l|) Σ_t c_i(t) c_j(t + l), by FFT cross-correlation of the influence rows.
        size = 1 << int(np.ceil(np.log2(2 * n)))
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
        return back @ (middle * max(1.0, floor)) @ back.T * (n / max(n - p, 1))


def robust_scale(residuals: np.ndarray) -> float:
    """Normalised median absolute deviation: σ for Gaussian residuals."""
    if residuals.size == 0:
        return 0.0
    return MAD_TO_SIGMA * float(np.median(np.abs(residuals - np.median(residuals))))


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
    )


def noise_model(segments: Sequence[np.ndarray], max_order: int) -> NoiseModel:
    """The BIC-best AR(p) model, p ≤ ``max_order``, of one or more stretches of the same
    stationary process, fitted by Burg's method over all of them at once (less biased than
    Yule–Walker for strongly correlated wander, and always stationary)."""
    parts = [s - np.mean(s) for s in segments if s.size > 1]
    if not parts:
        return NoiseModel(np.zeros(1), 0.0)
    x = np.concatenate(parts)
    n = x.size
    # Position of each point inside its stretch: at order k only points ≥ k into their
    # stretch pair with a predecessor of the same stretch.
    position = np.concatenate([np.arange(p.size) for p in parts])
    order = int(max(0, min(max_order, min(p.size for p in parts) // POINTS_PER_AR_TERM)))
    polynomial = np.ones(1)
    variance = float(x @ x / n)
    best = (n * np.log(max(variance, 1e-300)), polynomial, variance)
    forward, backward = x.copy(), x.copy()
    for k in range(1, order + 1):
        valid = position >= k
        f = forward[valid]
        b = np.concatenate([[0.0], backward[:-1]])[valid]  # the predecessor's backward error
        reflection = -2 * (f @ b) / max(f @ f + b @ b, 1e-300)
        extended = np.concatenate([polynomial, [0.0]])
        polynomial = extended + reflection * extended[::-1]
        variance *= 1 - reflection**2
        forward[valid], backward[valid] = f + reflection * b, b + reflection * f
        bic = n * np.log(max(variance, 1e-300)) + k * np.log(n)
        if bic < best[0]:
            best = (bic, polynomial, variance)
    _, polynomial, variance = best
    # γ(l) = σ² Σ_j h_j h_{j+l} over the impulse response h of 1/A(z), long enough to decay.
    count = max(p.size for p in parts)
    length = IMPULSE_FACTOR * (count + 1)
    impulse = lfilter([1.0], polynomial, np.eye(1, length).ravel())
    size = 1 << int(np.ceil(np.log2(2 * length)))
    spectrum = np.fft.rfft(impulse, size)
    return NoiseModel(variance * np.fft.irfft(np.abs(spectrum) ** 2, size)[:count], variance)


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
