"""The gauge's drift, estimated from the unloaded parts of a test (METHOD.md section 5).

A strain gauge drifts slowly (temperature, relaxation of its elastic). Under load the
drift adds to the creep and cannot be told from it, so it is measured where the limb
is at rest: the lead-in, the settled part of each pause and the tail. The limb does
not come back to its starting circumference after a hold (the residual deformation,
which the paper's convention keeps in the later cycles' drops), so the levels of
these parts are not comparable: each part gets its own level, and the drift is what
they share, its rate. The drift d(t) is a quadratic in time over the whole test when
at least three unloaded parts are long enough, otherwise a straight line; d is zero
at the reference time (the middle of the parts used).

The estimate is linear in the bin means (least squares on the bins each part kept
after one robust pass), so its covariance under the recording's noise model, and the
consistency of the parts with one smooth drift, follow exactly (``uncertainty``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from estimator.regression import (
    NoiseModel,
    quadratic_forms,
    robust_scale,
    row_medians,
    stacked_rows,
)
from estimator.segments import Span

SCALE_S = 60.0  # time in minutes inside the fit: well-conditioned coefficients
MIN_QUADRATIC_PARTS = 3
OUTLIER = 5.0  # robust scales: a bin further from the fit is left out (motion, spikes)
RESOLUTION_M = 1e-6
INCONSISTENT_P = 1e-3
MAX_BIRGE = 1e4  # past this the parts say nothing about one drift
MIN_LEAD_S = 20.0  # a lead-in this long anchors the drift
CONSISTENT_Z = 5.0  # gross departures only: the χ² test below weighs the rest
QUICK_LAGS_S = 20.0
RECOVERY_FLOOR_M_PER_S = 0.3e-3 / 60  # slower departures are left to the χ² test


@dataclass(frozen=True)
class DriftFit:
    """d(t) = Σ_j θ_j τ^j (j = 1..order), τ = (t − t_ref) / SCALE_S, in m.

    ``alternative`` is the fit of the next lower order on the same bins (zeros when there
    is none): the spread between the two is the uncertainty of the drift's shape.
    ``parts`` are the bins of each unloaded part used, ``weights`` the rows (order × n)
    that map a part's bins to θ, ``slope_weights`` the weights of each part's own
    least-squares slope, ``part_slopes_m_per_s`` those slopes and ``times_s`` each part's
    mean time."""

    order: int
    t_ref_s: float
    coefficients: np.ndarray
    alternative: np.ndarray
    parts: tuple[slice, ...]
    weights: np.ndarray  # parts × order × n, zero-padded
    slope_weights: np.ndarray  # parts × n
    times_s: np.ndarray
    part_slopes_m_per_s: np.ndarray
    unloaded_s: float
    rejected_s: tuple[float, ...] = ()

    def basis(self, t_s: np.ndarray | float) -> np.ndarray:
        """[τ, τ²][:order] at each time (last axis)."""
        if isinstance(t_s, float | int):
            tau = (float(t_s) - self.t_ref_s) / SCALE_S
            return np.array([tau, tau * tau][: self.order])
        tau = (np.asarray(t_s, dtype=float) - self.t_ref_s) / SCALE_S
        return np.stack([tau**j for j in range(1, self.order + 1)], axis=-1)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        """d(t) in m; zeros without a drift model."""
        if self.order == 0:
            return np.zeros_like(np.asarray(t_s, dtype=float))
        values: np.ndarray = self.basis(t_s) @ self.coefficients
        return values

    def rate_m_per_s(self, t_s: float) -> float:
        """d'(t) in m/s."""
        if self.order == 0:
            return 0.0
        tau = (t_s - self.t_ref_s) / SCALE_S
        per_scale = sum(j * c * tau ** (j - 1) for j, c in enumerate(self.coefficients, 1))
        return float(per_scale) / SCALE_S

    def change_m(self, t0_s: float, t1_s: float, coefficients: np.ndarray | None = None) -> float:
        """d(t1) − d(t0) (with other coefficients when given)."""
        if self.order == 0:
            return 0.0
        theta = (self.coefficients if coefficients is None else coefficients).tolist()
        a, b = ((t - self.t_ref_s) / SCALE_S for t in (t0_s, t1_s))
        return sum(v * (b ** (j + 1) - a ** (j + 1)) for j, v in enumerate(theta))

    def shape_change_m(self, t0_s: float, t1_s: float) -> float:
        """How much d(t1) − d(t0) differs between this fit and the lower-order one."""
        if self.order < 2:
            return 0.0
        return self.change_m(t0_s, t1_s) - self.change_m(t0_s, t1_s, self.alternative)


NO_DRIFT = DriftFit(
    0,
    0.0,
    np.zeros(0),
    np.zeros(0),
    (),
    np.zeros((0, 0, 0)),
    np.zeros((0, 0)),
    np.zeros(0),
    np.zeros(0),
    0.0,
)


@dataclass(frozen=True)
class DriftUncertainty:
    """The covariance of θ under the noise model (inflated by the Birge ratio when the
    parts disagree more than their noise allows), and that consistency test."""

    covariance: np.ndarray
    chi_square: float
    dof: int
    p_value: float

    @property
    def inconsistent(self) -> bool:
        return self.dof > 0 and self.p_value < INCONSISTENT_P

    def change_variance(self, drift: DriftFit, t0_s: float, t1_s: float) -> float:
        """Var(d(t1) − d(t0)) (in plain floats: a 2 × 2 form, many times per recording)."""
        if drift.order == 0:
            return 0.0
        a, b = ((t - drift.t_ref_s) / SCALE_S for t in (t0_s, t1_s))
        g = [b - a, b * b - a * a][: drift.order]
        c = self.covariance.tolist()
        return sum(g[i] * c[i][j] * g[j] for i in range(drift.order) for j in range(drift.order))

    def rate_se_m_per_s(self, drift: DriftFit, t_s: float) -> float:
        if drift.order == 0:
            return 0.0
        tau = (t_s - drift.t_ref_s) / SCALE_S
        g = np.array([j * tau ** (j - 1) for j in range(1, drift.order + 1)]) / SCALE_S
        return math.sqrt(max(float(g @ self.covariance @ g), 0.0))


NO_UNCERTAINTY = DriftUncertainty(np.zeros((0, 0)), 0.0, 0, 1.0)


def fit_drift(t: np.ndarray, c: np.ndarray, spans: Sequence[Span]) -> DriftFit:
    """The drift of the bin means (t, c) (steps already taken out) over the unloaded
    ``spans``; NO_DRIFT when there are none.

    After a release the limb recovers, and a pause that still recovers rises faster than
    the gauge drifts: where the test has a lead-in (the one stretch no hold has touched),
    a later unloaded part whose slope differs from the lead-in's by more than
    CONSISTENT_Z standard errors (a quick one, from its own residuals) and by more than
    RECOVERY_FLOOR_M_PER_S is left out and listed in ``rejected_s``. The parts are
    stacked into one zero-padded array, so that each step is a few array operations."""
    unloaded = [s for s in spans if s.kind == "unloaded"]
    if not unloaded:
        return NO_DRIFT
    real, tt = stacked_rows([t[s.bins] for s in unloaded])
    _, cc = stacked_rows([c[s.bins] for s in unloaded])
    used, rejected = _consistent_parts(unloaded, real, tt, cc)
    real, tt, cc = real[used], tt[used], cc[used]
    parts = tuple(unloaded[i].bins for i in np.flatnonzero(used))
    order = 2 if len(parts) >= MIN_QUADRATIC_PARTS else 1
    t_ref = 0.5 * (float(t[parts[0].start]) + float(t[parts[-1].stop - 1]))
    tau = (tt - t_ref) / SCALE_S
    powers = np.stack([tau, tau * tau], axis=-1)[..., :order]
    theta, _ = _least_squares(powers, cc, real)
    # One robust pass: leave out the bins far from the first fit (motion, spikes), each part
    # about its own median.
    residual = cc - powers @ theta
    counts = np.count_nonzero(real, axis=1)
    residual = np.where(real, residual - row_medians(residual, real, counts)[:, None], 0.0)
    limit = max(OUTLIER * robust_scale(residual[real]), RESOLUTION_M)
    keep = real & (np.abs(residual) <= limit)
    theta, weights = _least_squares(powers, cc, keep)
    alternative = np.zeros(order)
    if order == 2:
        # τ less its part means is the first column either way: the linear fit shares it.
        alternative[:1] = _least_squares(powers[..., :1], cc, keep)[0]
    slopes = _slope_weights(tt, keep)
    kept = np.count_nonzero(keep, axis=1)
    return DriftFit(
        order=order,
        t_ref_s=t_ref,
        coefficients=theta,
        alternative=alternative,
        parts=parts,
        weights=weights,
        slope_weights=slopes,
        times_s=np.sum(np.where(keep, tt, 0.0), axis=1) / kept,
        part_slopes_m_per_s=np.sum(slopes * cc, axis=1),
        unloaded_s=float(sum(t[p.stop - 1] - t[p.start] for p in parts)),
        rejected_s=tuple(rejected),
    )


def _consistent_parts(
    unloaded: Sequence[Span], real: np.ndarray, t: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, list[float]]:
    """Which of the stacked unloaded parts to use, and the mean times of those left out
    (see fit_drift)."""
    used = np.ones(len(unloaded), dtype=bool)
    lead = unloaded[0]
    counts = np.count_nonzero(real, axis=1)
    durations = np.max(np.where(real, t, -np.inf), axis=1) - t[:, 0]
    if lead.cycle is not None or durations[0] < MIN_LEAD_S or len(unloaded) == 1:
        return used, []
    slope, se = _quick_slopes(real, t, c, counts)
    departure = np.abs(slope - slope[0])
    allowed = np.maximum(CONSISTENT_Z * np.hypot(se, se[0]), RECOVERY_FLOOR_M_PER_S)
    used[1:] = departure[1:] <= allowed[1:]
    means = np.sum(np.where(real, t, 0.0), axis=1) / counts
    return used, [float(m) for m in means[~used]]


def _quick_slopes(
    real: np.ndarray, t: np.ndarray, c: np.ndarray, counts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each stacked part's least-squares slope and a rough SE: its residuals' long-run
    variance (Bartlett weights over QUICK_LAGS_S) times the slope weights' sum of squares."""
    weights = _slope_weights(t, real)
    slope = np.sum(weights * c, axis=1)
    means_t = np.sum(np.where(real, t, 0.0), axis=1) / counts
    means_c = np.sum(np.where(real, c, 0.0), axis=1) / counts
    residual = np.where(real, c - means_c[:, None] - slope[:, None] * (t - means_t[:, None]), 0.0)
    width = float(np.median(t[:, 1] - t[:, 0])) if t.shape[1] > 1 else 1.0
    lags = min(t.shape[1] - 1, max(1, round(QUICK_LAGS_S / width)))
    size = 1 << int(np.ceil(np.log2(2 * t.shape[1])))
    gamma = np.fft.irfft(np.abs(np.fft.rfft(residual, size)) ** 2, size)[:, : lags + 1]
    gamma /= counts[:, None]
    bartlett = 1 - np.arange(1, lags + 1) / (lags + 1)
    long_run = gamma[:, 0] + 2 * (gamma[:, 1:] @ bartlett)
    return slope, np.sqrt(np.maximum(long_run, 0.0) * np.sum(weights**2, axis=1))


def _least_squares(
    powers: np.ndarray, c: np.ndarray, keep: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """θ of c ≈ level_p + Σ_j θ_j τ^j over the kept bins of the stacked parts, and each
    part's weights (parts × order × n): θ = Σ_p W_p c_p. Each part has its own level, so
    its powers enter less their means over its kept bins."""
    counts = np.maximum(np.count_nonzero(keep, axis=1), 1)
    means = np.sum(np.where(keep[..., None], powers, 0.0), axis=1) / counts[:, None]
    x = np.where(keep[..., None], powers - means[:, None, :], 0.0)
    # Matrix products rather than einsum, whose generic loops cost several times more here.
    flat = x.reshape(-1, x.shape[-1])
    weights = np.swapaxes(x @ np.linalg.pinv(flat.T @ flat).T, 1, 2)
    theta = np.sum(weights @ c[..., None], axis=0)[:, 0]
    return theta, weights


def _duration(slope_weights: np.ndarray) -> np.ndarray:
    """Each part's duration from its slope weights (Σ c² = 1 / Σ (t − t̄)² ≈ 12 / (n D²))."""
    n = np.count_nonzero(slope_weights, axis=1)
    total = np.sum(slope_weights**2, axis=1)
    return np.asarray(np.sqrt(12.0 / np.maximum(n * total, 1e-300)))


def _slope_weights(t: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """The weights of each stacked part's own least-squares slope (m/s) over its kept bins."""
    counts = np.maximum(np.count_nonzero(keep, axis=1), 1)
    means = np.sum(np.where(keep, t, 0.0), axis=1) / counts
    centred = np.where(keep, t - means[:, None], 0.0)
    return np.asarray(centred / np.maximum(np.sum(centred**2, axis=1), 1e-300)[:, None])


def drift_uncertainty(drift: DriftFit, noise: NoiseModel) -> DriftUncertainty:
    """Cov(θ) = Σ_p W_p Γ W_pᵀ under ``noise`` (the parts lie far apart: independent), and
    the χ² of each part's own slope against the fitted rate at its mean time."""
    if drift.order == 0:
        return NO_UNCERTAINTY
    rows = np.concatenate([drift.weights, drift.slope_weights[:, None, :]], axis=1)
    forms = quadratic_forms(rows, noise)
    covariance = np.sum(forms[:, : drift.order, : drift.order], axis=0)
    # Never below what the gauge's resolution allows over each part's duration.
    durations = _duration(drift.slope_weights)
    slope_variance = np.maximum(
        forms[:, drift.order, drift.order], (RESOLUTION_M / np.maximum(durations, 1.0)) ** 2
    )
    # Each part's own slope against the fitted rate at its mean time (what a line through
    # a quadratic measures there).
    predicted = np.array([drift.rate_m_per_s(float(t)) for t in drift.times_s])
    chi_square = float(np.sum((drift.part_slopes_m_per_s - predicted) ** 2 / slope_variance))
    dof = len(drift.parts) - drift.order
    if dof <= 0:
        return DriftUncertainty(covariance, chi_square, 0, 1.0)
    birge = min(max(1.0, chi_square / dof), MAX_BIRGE)
    return DriftUncertainty(covariance * birge, chi_square, dof, float(chi2.sf(chi_square, dof)))
