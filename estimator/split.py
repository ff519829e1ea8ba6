"""Splitting a hold into its undrained drop and its drained creep (METHOD.md section 5).

What the gauge added on its own (the steps found in the quiet stretches, steps.py,
and the drift estimated from the unloaded parts, drift.py) is taken out first. Then
a robust straight line is fitted to C(t) over the later part of each hold, once the
fast undrained transient has died out, and extrapolated back to the moment the
plateau was reached: that intercept ends the undrained stage. The undrained drop
ΔC_u is measured from the circumference at the start of the test (C_0: the baseline
before the first hold), so that later cycles include the residual deformation of
earlier ones (the paper's convention); the drop from the hold's own pre-load
baseline is given beside it. The drained change ΔC_d is the intercept minus a robust
local level at the end of the hold, the paper's cumulative u_ed, and its rate
−ΔC_d / Δt is what eq. 22's v is made of.

Standard errors come from the sandwich of the robust fit under an autoregressive
model of the residuals (regression.py), because pulse and gauge noise are
correlated in time; ``split_holds`` pools that model over all holds of a recording,
which makes the standard errors much steadier, and gives back to it the slow noise
that the fitted lines absorbed. The drift and the steps carry their own noise into
every number that spans them. The recording is averaged into bins once for all
holds, and the creep lines and their covariances are computed together, as one
stacked problem each (regression.py): what costs is the number of array
operations, not their length.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, TypeVar

import numpy as np
from scipy.signal.windows import tukey
from scipy.stats import t as student_t

from estimator.binning import bin_means, bin_width_s
from estimator.cycles import Hold
from estimator.drift import NO_DRIFT, NO_UNCERTAINTY, DriftFit, DriftUncertainty, drift_uncertainty
from estimator.errors import AnalysisError
from estimator.flags import Flag, cycle_name, minutes_seconds
from estimator.recording import BinnedRecording
from estimator.regression import (
    TUKEY_C,
    FunctionalBasis,
    NoiseModel,
    RobustFit,
    influence_rows,
    line_absorption,
    median,
    noise_model,
    restore_absorbed,
    robust_fits,
    robust_scale,
    row_medians,
    row_robust_scales,
    running_medians,
    stacked_rows,
    trend_lines,
)
from estimator.steps import Step, cumulative_steps, describe, step_variances, steps_between

TRANSIENT_S = 20.0  # the undrained transient lasts a few seconds; skip at least this much
TRANSIENT_FRACTION = 0.2  # ... or this share of a long hold
RELEASE_MARGIN_S = 1.0  # stop the fit before the deflation ramp
MIN_FIT_S = 20.0
MIN_FIT_BINS = 10
BASELINE_S = 15.0  # pre-load window, ending BASELINE_MARGIN_S before the ramp
BASELINE_MARGIN_S = 1.0
LEVEL_S = 10.0  # the end-of-hold level: a robust mean over this long before the fit ends
CORRELATION_S = 10.0  # residual correlation modelled this far apart (pulse, wander, breathing)
MIN_CORRELATION_S = 3.0  # ... and at least this far, even where the fit residuals hide it
TAPER = 0.5  # share of the creep fit window in cosine fade-in and fade-out
CREEP_Z = 3.5  # ΔC_d / SE needed to call it creep, for a well-known SE (scaled up by t below)
Z95 = 1.959964
# The noise model's own uncertainty (``_noise_dof``): the long-run variance of an AR(1)
# wander of time constant τ fitted to T seconds is known to Var(ln V) ≈ 8τ/T, as well as a
# χ² of ν = 2 / Var(ln V) = T / (4τ) degrees of freedom.
DOF_PER_CORRELATION = 4.0
DOF_PER_WINDOW = 2.0  # a window's slope-scale noise: about a sine and a cosine's worth
MIN_DOF = 2.0
CURVATURE_Z = 4.0  # the creep is clearly curved when its quadratic term is this significant
CURVATURE_SHARE = 0.5  # ... and its rate changes by at least half across the fit window
MIN_HOLD_S = 60.0
ARTEFACT_WINDOW_S = 5.0  # an artefact stands out from the residuals this long around it
NOISE_SAMPLES = 1024
BASELINE_OUTLIER = 4.0  # robust scales from the median: beyond, a baseline point is a spike
RESOLUTION_M = 1e-6  # below any strain gauge's resolution: never an outlier
DRIFT_LIMIT_M_PER_S = 0.5e-3 / 60.0  # 0.5 mm/min
NOISIER = 3.0  # a hold this many times noisier than the median hold keeps its own noise
MM_PER_MIN = 1e3 * 60.0

T = TypeVar("T")


@dataclass(frozen=True)
class HoldSplit:
    """The undrained/drained split of one hold; lengths in m, times in s.

    ``delta_c_undrained_m`` = reference − intercept, the reference being C_0, the
    baseline before the first hold of the test (``reference_m``; the hold's own baseline
    when it is split alone or the test has none); ``delta_c_undrained_own_m`` =
    own baseline − intercept. ``slope_m_per_s`` is the creep line's slope (negative
    while squeezing); ``delta_c_drained_m`` = intercept − the level at the end of the
    hold (``release_level_m``), accumulated over ``drained_s`` seconds (positive for a
    further decrease). ``noise_m`` is the robust scale of the raw samples about the
    creep line. Standard errors are measurement noise (the hold's own, and that of the
    drift and steps taken out); ``noise_dof`` is how many degrees of freedom they rest
    on. ``curvature`` is the relative change of the creep rate across the fit window
    (negative when it slows down); ``*_shape_m`` how much ΔC_u and ΔC_d change
    with a drift of the next lower order.
    """

    baseline_m: float
    intercept_m: float
    delta_c_undrained_m: float
    slope_m_per_s: float
    slope_se_m_per_s: float
    delta_c_drained_m: float
    creep_detected: bool
    noise_m: float
    fit_start_s: float
    fit_end_s: float
    findings: tuple[Flag, ...] = ()
    delta_c_undrained_se_m: float = 0.0
    reference_m: float | None = None
    delta_c_undrained_own_m: float = math.nan
    delta_c_undrained_own_se_m: float = math.nan
    release_level_m: float = math.nan
    drained_s: float = math.nan
    delta_c_drained_se_m: float = math.nan
    curvature: float = math.nan
    curvature_z: float = math.nan
    drift_over_hold_m: float = 0.0
    undrained_shape_m: float = 0.0
    drained_shape_m: float = 0.0
    noise_dof: float = math.inf

    @property
    def flags(self) -> tuple[str, ...]:
        """The findings' sentences."""
        return tuple(f.message for f in self.findings)

    @property
    def creep_z(self) -> float:
        """slope / SE: how many standard errors the creep line's slope is from zero."""
        if self.slope_se_m_per_s > 0:
            return self.slope_m_per_s / self.slope_se_m_per_s
        return -math.inf if self.slope_m_per_s < 0 else 0.0

    @property
    def drained_slope_m_per_s(self) -> float:
        """−ΔC_d / Δt: the paper's creep rate of the circumference (negative while squeezing)."""
        return -self.delta_c_drained_m / self.drained_s

    @property
    def drained_slope_se_m_per_s(self) -> float:
        return self.delta_c_drained_se_m / self.drained_s

    @property
    def drained_z(self) -> float:
        """ΔC_d / SE: how many standard errors the drained change is from zero."""
        if self.delta_c_drained_se_m > 0:
            return self.delta_c_drained_m / self.delta_c_drained_se_m
        return math.inf if self.delta_c_drained_m > 0 else 0.0

    @property
    def quantile(self) -> float:
        """The two-sided 95 % quantile for these standard errors (Student t, ``noise_dof``)."""
        return noise_quantile(self.noise_dof)


@lru_cache(maxsize=256)
def noise_quantile(dof: float) -> float:
    """t_{0.975, ν}: 1.96 for a well-known noise model, more when it rests on little data
    (cached: the holds of a recording share their ν)."""
    return Z95 if not math.isfinite(dof) else float(student_t.ppf(0.975, dof))


@dataclass(frozen=True)
class Correction:
    """What the gauge added on its own, taken out of C(t) before the split: the steps
    found and the drift (drift.py)."""

    steps: tuple[Step, ...] = ()
    drift: DriftFit = NO_DRIFT

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        return np.asarray(cumulative_steps(self.steps, t_s) + self.drift(t_s))

    @property
    def active(self) -> bool:
        return bool(self.steps) or self.drift.order > 0


NO_CORRECTION = Correction()


@dataclass(frozen=True)
class SplitSet:
    """The splits of one recording's holds, with what they share: the residual noise
    model, the uncertainty of the drift and the variance of each step's size."""

    splits: list[HoldSplit | AnalysisError]
    noise: NoiseModel
    drift: DriftUncertainty = NO_UNCERTAINTY
    step_variances: np.ndarray = field(default_factory=lambda: np.zeros(0))
    noise_dof: float = math.inf


def split_hold(t_s: np.ndarray, circumference_m: np.ndarray, hold: Hold) -> HoldSplit:
    """Split ``hold`` of the curve C(t) (METHOD.md section 5), its drop measured from its
    own baseline; AnalysisError when too little of the hold remains after the transient
    or there is no baseline before inflation."""
    (split,) = split_holds(t_s, circumference_m, [hold])
    if isinstance(split, AnalysisError):
        raise split
    return split


def split_holds(
    t_s: np.ndarray,
    circumference_m: np.ndarray,
    holds: Sequence[Hold],
    *,
    bins: BinnedRecording | None = None,
    correction: Correction = NO_CORRECTION,
) -> list[HoldSplit | AnalysisError]:
    """Split every hold of one recording (``split_test``); each entry is the split, or the
    AnalysisError that says why that hold cannot be split."""
    return split_test(t_s, circumference_m, holds, bins=bins, correction=correction).splits


def split_test(
    t_s: np.ndarray,
    circumference_m: np.ndarray,
    holds: Sequence[Hold],
    *,
    bins: BinnedRecording | None = None,
    correction: Correction = NO_CORRECTION,
) -> SplitSet:
    """Split every hold of one recording, with the noise model pooled over all of them (one
    gauge, one noise process: far steadier standard errors than hold by hold), after
    taking ``correction`` out. The drops are measured from the baseline before the
    earliest hold (C_0) unless that hold starts loaded. ``bins``, the recording's bin
    means (``Recording.binned``) when they are known, spares binning again."""
    # Each step runs over the holds still standing; a hold that fails a step keeps its error.
    if bins is None:
        width = bin_width_s(t_s)
        binned = _binned_span(t_s, circumference_m, holds, width)
    else:
        width, binned = bins.width_s, (bins.t_s, bins.circumference_m)
    if correction.active:
        binned = (binned[0], binned[1] - correction(binned[0]))
    windows = [_attempt(_fit_window, binned, hold) for hold in holds]
    fit_windows = [w for w in windows if isinstance(w, _FitWindow)]
    creeps = _creep_fits(fit_windows)
    lines = iter(
        zip(
            creeps,
            _raw_noise(t_s, circumference_m, fit_windows, creeps, correction),
            _baselines(t_s, circumference_m, fit_windows, correction),
            strict=True,
        )
    )
    prepared = [
        w if isinstance(w, AnalysisError) else _attempt(_prepare, w, *next(lines), width)
        for w in windows
    ]
    fitted = [p for p in prepared if isinstance(p, _Prepared)]
    # Which creeps are clearly curved is judged against the noise without anyone's curvature
    # (a curved creep's own departure from its line would otherwise pass for slow noise and
    # hide it); only those holds then enter the noise model less their quadratic component.
    # The pool of holds and the functionals do not depend on which holds are curved:
    # found once for both noise models.
    everyone = frozenset(p.hold.index for p in fitted)
    pool = _noise_pool(fitted)
    functionals = _functionals(fitted)
    psi_noise = _pooled_noise(pool, _psi, everyone)
    covariances, dof = _functional_covariances(fitted, functionals, psi_noise)
    curved = _clearly_curved(fitted, covariances)
    if curved != everyone:
        psi_noise = _pooled_noise(pool, _psi, curved)
        covariances, dof = _functional_covariances(fitted, functionals, psi_noise)
    residual_noise = _pooled_noise(pool, _kept_residuals, curved)
    noisier = pool.noisier
    forms = iter(covariances)
    trends = iter(_trends([p.pause_end for p in fitted], residual_noise))
    drift = drift_uncertainty(correction.drift, residual_noise)
    step_var = step_variances(correction.steps, residual_noise)
    shared = _Shared(
        correction=correction,
        drift=drift,
        step_variances=step_var,
        residual_noise=residual_noise,
        dof=dof,
        reference=_reference(holds, prepared, residual_noise),
        width_s=width,
    )
    splits: list[HoldSplit | AnalysisError] = [
        p
        if isinstance(p, AnalysisError)
        else _finish(p, next(forms), next(trends), noisier.get(p.hold.index, 1.0), shared)
        for p in prepared
    ]
    return SplitSet(splits, residual_noise, drift, step_var, dof)


def _attempt(action: Callable[..., T], *args: Any) -> T | AnalysisError:
    """``action(*args)``, or the AnalysisError it raised."""
    try:
        return action(*args)
    except AnalysisError as error:
        return error


def _window_start_s(hold: Hold) -> float:
    """Start of the samples a hold's split looks at: its pre-load baseline window."""
    return hold.t_inflate_s - BASELINE_MARGIN_S - BASELINE_S


def _binned_span(
    t_s: np.ndarray, circumference_m: np.ndarray, holds: Sequence[Hold], width: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bin means of C(t) over the span all holds look at, in one pass for all of them."""
    if not holds:
        return t_s[:0], circumference_m[:0]
    span = [min(_window_start_s(h) for h in holds), max(h.t_end_s for h in holds)]
    lo, hi = np.searchsorted(t_s, span, side="right")
    t, (c,) = bin_means(t_s[lo:hi], width, circumference_m[lo:hi])
    return t, c


@dataclass(frozen=True)
class _Prepared:
    """The fits of one hold, before the noise model gives them standard errors."""

    hold: Hold
    name: str
    creep: RobustFit
    fitted_c: np.ndarray
    baseline_m: float
    baseline_points: int
    baseline_t_s: float
    pause_end: tuple[np.ndarray, np.ndarray] | None  # (t, C) at the end of the pause
    level_m: float
    level_t_s: float
    level_weights: np.ndarray  # over the fitted bins: the end-of-hold level's weights
    curvature_weights: np.ndarray  # over the fitted bins: the quadratic term's weights
    noise_m: float
    fit_start_s: float
    fit_end_s: float
    lags: int
    least_lags: int
    artefacts: int


@dataclass(frozen=True)
class _FitWindow:
    """The bins (t, C) a hold's split looks at, and which of them the creep line fits."""

    hold: Hold
    name: str
    t: np.ndarray
    c: np.ndarray
    design: np.ndarray  # [1, t − t_plateau] over the fitted bins
    fitted_t: np.ndarray
    fitted_c: np.ndarray
    fit_start_s: float
    fit_end_s: float


@dataclass(frozen=True)
class _Reference:
    """C_0: the baseline before the test's first hold, the number of averaged points it
    rests on, its mean time and its variance under the noise model (the same for every
    hold: computed once); ``level_m`` None when the test has none."""

    level_m: float | None
    points: int = 0
    t_s: float = math.nan
    variance_m2: float = 0.0


@dataclass(frozen=True)
class _Shared:
    correction: Correction
    drift: DriftUncertainty
    step_variances: np.ndarray
    residual_noise: NoiseModel
    dof: float
    reference: _Reference
    width_s: float


def _fit_window(binned: tuple[np.ndarray, np.ndarray], hold: Hold) -> _FitWindow:
    """The window of ``hold`` in the bin means ``binned`` = (t, C) and its creep-fit part."""
    name = cycle_name(hold.index, hold.pressure_mmhg)
    fit_start = hold.t_plateau_s + max(TRANSIENT_S, TRANSIENT_FRACTION * hold.hold_s)
    fit_end = hold.t_release_s - (0.0 if hold.truncated else RELEASE_MARGIN_S)
    if fit_end - fit_start < MIN_FIT_S:
        raise AnalysisError(
            f"{name}: the hold lasts {hold.hold_s:.0f} s after the plateau; at least "
            f"{TRANSIENT_S + MIN_FIT_S + RELEASE_MARGIN_S:.0f} s are needed to fit the creep "
            "after the undrained transient"
        )
    lo, hi = np.searchsorted(binned[0], [_window_start_s(hold), hold.t_end_s], side="right")
    t, c = binned[0][lo:hi], binned[1][lo:hi]

    in_fit = _between(t, fit_start, fit_end)
    if in_fit.stop - in_fit.start < MIN_FIT_BINS:
        raise AnalysisError(f"{name}: too few samples between {fit_start:.0f} and {fit_end:.0f} s")
    design = np.column_stack([np.ones(in_fit.stop - in_fit.start), t[in_fit] - hold.t_plateau_s])
    return _FitWindow(hold, name, t, c, design, t[in_fit], c[in_fit], fit_start, fit_end)


def _between(t: np.ndarray, low: float, high: float) -> slice:
    """The bins with low ≤ t ≤ high, as a slice: bin times increase, so two binary searches
    replace a mask and the copies it would index."""
    return slice(int(np.searchsorted(t, low)), int(np.searchsorted(t, high, side="right")))


def _creep_fits(windows: Sequence[_FitWindow]) -> list[RobustFit]:
    """The robust creep lines of all holds, fitted together."""
    if not windows:
        return []
    return robust_fits(
        [w.design for w in windows],
        [w.fitted_c for w in windows],
        tapers=[_taper(w.design.shape[0]) for w in windows],
        min_scale=RESOLUTION_M,
    )


def _raw_noise(
    t_s: np.ndarray,
    circumference_m: np.ndarray,
    windows: Sequence[_FitWindow],
    creeps: Sequence[RobustFit],
    correction: Correction,
) -> list[float]:
    """The robust scale of the raw samples about each creep line, from at most
    NOISE_SAMPLES evenly spread samples of its fit window (which holds raw samples: it
    spans at least MIN_FIT_BINS bins). All windows at once, as one padded gather."""
    if not windows:
        return []
    first, last = np.searchsorted(t_s, [[w.fit_start_s, w.fit_end_s] for w in windows]).T
    stride = np.maximum(1, (last - first) // NOISE_SAMPLES)
    counts = -((first - last) // stride)  # the length of range(first, last, stride)
    steps = np.arange(counts.max())
    real = steps < counts[:, None]
    index = np.where(real, first[:, None] + stride[:, None] * steps, 0)
    coefficients = np.array([creep.coefficients for creep in creeps])
    plateau = np.array([[w.hold.t_plateau_s] for w in windows])
    times = t_s[index]
    line = coefficients[:, :1] + coefficients[:, 1:] * (times - plateau)
    values = circumference_m[index]
    if correction.active:
        values = values - correction(times)
    scales: list[float] = row_robust_scales(values - line, real, counts).tolist()
    return scales


def _prepare(
    window: _FitWindow,
    creep: RobustFit,
    noise_m: float,
    baseline: tuple[float, int, float] | AnalysisError,
    width: float,
) -> _Prepared:
    """The fits of one hold from its window, its creep line, the raw noise scale about that
    line and its baseline (``_baselines``: level, points, mean time; or the error)."""
    if isinstance(baseline, AnalysisError):
        raise baseline
    hold, t, c = window.hold, window.t, window.c
    level, points, when = baseline
    end_level, end_time, end_weights = _end_level(window, creep)
    return _Prepared(
        hold=hold,
        name=window.name,
        creep=creep,
        fitted_c=window.fitted_c,
        baseline_m=level,
        baseline_points=points,
        baseline_t_s=when,
        pause_end=_pause_end(t, c, hold),
        level_m=end_level,
        level_t_s=end_time,
        level_weights=end_weights,
        curvature_weights=_curvature_weights(window.design.shape[0]),
        noise_m=noise_m,
        fit_start_s=window.fit_start_s,
        fit_end_s=window.fit_end_s,
        lags=math.ceil(CORRELATION_S / width),
        least_lags=math.ceil(MIN_CORRELATION_S / width),
        artefacts=_artefacts(creep, width),
    )


def _end_level(window: _FitWindow, creep: RobustFit) -> tuple[float, float, np.ndarray]:
    """The robust local level at the end of the hold (the mean of the last LEVEL_S of the
    fitted bins that the creep fit kept), its mean time, and its weights over the fitted
    bins."""
    t = window.fitted_t
    last = (t >= t[-1] - LEVEL_S) & ~creep.outlying
    if np.count_nonzero(last) < 2:
        last = t >= t[-1] - LEVEL_S
    weights = last / np.count_nonzero(last)
    return float(weights @ window.fitted_c), float(weights @ t), weights


def _curvature_weights(points: int) -> np.ndarray:
    """The weights of the quadratic coefficient (per bin², over ``points`` evenly spaced
    bins) of a fit of [1, t, t²] under the taper."""
    return _curvature_basis(points)[0]


def _without_curvature(values: np.ndarray) -> np.ndarray:
    """``values`` (over a creep fit's bins) less their quadratic component: what the noise
    model sees, so that a curved creep's systematic departure from its line is not taken
    for slow noise."""
    weights, orthogonal = _curvature_basis(values.size)
    return np.asarray(values - float(weights @ values) * orthogonal)


@lru_cache(maxsize=64)
def _curvature_basis(points: int) -> tuple[np.ndarray, np.ndarray]:
    """t² made orthogonal to the line under the taper (over ``points`` evenly spaced bins),
    and the weights that project onto it (holds of one protocol share their length:
    computed once)."""
    prior = _taper(points)
    t = np.arange(points, dtype=float)
    centred = t - np.average(t, weights=prior)
    basis = np.column_stack([np.ones_like(t), centred])
    square = centred**2
    root = np.sqrt(prior)
    fitted, *_ = np.linalg.lstsq(basis * root[:, None], square * root, rcond=None)
    orthogonal = square - basis @ fitted
    weighted = prior * orthogonal
    weights: np.ndarray = weighted / float(weighted @ orthogonal)
    weights.flags.writeable = False
    orthogonal.flags.writeable = False
    return weights, orthogonal


def _artefacts(fit: RobustFit, width: float) -> int:
    """How many of the points the fit left out stand out from their neighbours, as motion
    artefacts do. Points that a smooth curvature of the creep leaves far from the straight
    line (a noise-free curve's residual scale is tiny) follow their neighbours: not counted."""
    if not fit.rejected:
        return 0
    size = 2 * round(ARTEFACT_WINDOW_S / width / 2) + 1
    departure = fit.residuals - running_medians(fit.residuals, size)
    scale = max(robust_scale(departure), RESOLUTION_M)
    return int(np.count_nonzero(fit.outlying & (np.abs(departure) > TUKEY_C * scale)))


@lru_cache(maxsize=64)
def _absorption(points: int, lags: int) -> np.ndarray:
    """How the creep line of ``points`` bins takes noise out of its residuals (bins are
    evenly spaced but for rare gaps; computed once per length)."""
    kernel = line_absorption(_taper(points), lags)
    kernel.flags.writeable = False
    return kernel


@lru_cache(maxsize=64)
def _taper(points: int) -> np.ndarray:
    """The fit's prior weights (holds of one protocol share their length: computed once)."""
    weights: np.ndarray = tukey(points, TAPER)
    weights.flags.writeable = False
    return weights


@dataclass(frozen=True)
class _NoisePool:
    """The holds the noise models are pooled over, the AR orders they allow, the line
    absorption kernel of each, and the holds left out as much noisier than the others
    (with the factor their variances are scaled by)."""

    pooled: tuple[_Prepared, ...]
    lags: int
    least: int
    kernels: tuple[np.ndarray, ...]
    noisier: dict[int, float]


def _noise_pool(prepared: Sequence[_Prepared]) -> _NoisePool:
    """The holds whose fits the noise models pool: for a hold much noisier than the others
    (a slip or movement the step search missed), the factor its variances are scaled by;
    such a hold stays out of the pool, so that it cannot inflate the others'."""
    scales = np.array([p.creep.scale for p in prepared])
    noisier: dict[int, float] = {}
    pooled = list(prepared)
    if len(prepared) >= 3:
        typical = float(np.median(scales))
        for p, scale in zip(prepared, scales.tolist(), strict=True):
            if typical > 0 and scale > NOISIER * typical:
                noisier[p.hold.index] = (scale / typical) ** 2
        pooled = [p for p in prepared if p.hold.index not in noisier]
    lags = max((p.lags for p in pooled), default=0)
    least = max((p.least_lags for p in pooled), default=0)
    kernels = tuple(_absorption(p.creep.design.shape[0], lags + 1) for p in pooled)
    return _NoisePool(tuple(pooled), lags, least, kernels, noisier)


def _psi(p: _Prepared) -> np.ndarray:
    return p.creep.psi


def _kept_residuals(p: _Prepared) -> np.ndarray:
    return p.creep.kept_residuals


def _pooled_noise(
    pool: _NoisePool, series: Callable[[_Prepared], np.ndarray], curved: frozenset[int]
) -> NoiseModel:
    """The AR model of one series of the pooled creep fits: ψ(e) (for the sandwich) or the
    residuals (for the baseline), with the noise the lines absorbed given back. The holds
    in ``curved`` (indices) enter less their quadratic component: a clearly curved creep's
    departure from its line is no noise."""

    def seen(p: _Prepared) -> np.ndarray:
        values = series(p)
        return _without_curvature(values) if p.hold.index in curved else values

    model = noise_model([seen(p) for p in pool.pooled], pool.lags, pool.least)
    return restore_absorbed(model, pool.kernels)


@dataclass(frozen=True)
class _Functionals:
    """For each hold, the weights over its fitted bins of its intercept, slope, intercept −
    end level (ΔC_d) and quadratic term (k × 4 × n), in the basis that their covariances
    under a noise model are computed in."""

    rows: np.ndarray
    basis: FunctionalBasis


def _functionals(prepared: Sequence[_Prepared]) -> _Functionals | None:
    """The holds' functionals (``_Functionals``); None without a hold."""
    if not prepared:
        return None
    influence = influence_rows([p.creep for p in prepared])
    rows = np.zeros((len(prepared), 4, influence.shape[2]))
    rows[:, :2] = influence
    for row, p in zip(rows, prepared, strict=True):
        n = p.level_weights.size
        row[2] = row[0]
        row[2, :n] -= p.level_weights
        row[3, :n] = p.curvature_weights
    return _Functionals(rows, FunctionalBasis.of(rows))


def _functional_covariances(
    prepared: Sequence[_Prepared], functionals: _Functionals | None, psi_noise: NoiseModel
) -> tuple[np.ndarray, float]:
    """For each hold (k × 4 × 4): the covariance of its intercept, slope, intercept − end
    level (ΔC_d) and quadratic term (``_functionals``), under the sandwich's noise model;
    and the degrees of freedom those rest on (``_noise_dof``)."""
    if functionals is None:
        return np.zeros((0, 4, 4)), math.inf
    rows = functionals.rows
    forms = functionals.basis.forms(psi_noise)
    return forms, _noise_dof(prepared, psi_noise, forms[:, 1, 1], np.sum(rows[:, 1] ** 2, axis=1))


def _clearly_curved(prepared: Sequence[_Prepared], covariances: np.ndarray) -> frozenset[int]:
    """The holds whose quadratic term stands CURVATURE_Z standard errors out."""
    return frozenset(
        p.hold.index
        for p, covariance in zip(prepared, covariances, strict=True)
        if covariance[3, 3] > 0
        and abs(float(p.curvature_weights @ p.fitted_c))
        >= CURVATURE_Z * math.sqrt(covariance[3, 3])
    )


def _curvature_limit(dof: float) -> float:
    """CURVATURE_Z for a well-known noise model, more where it rests on little data."""
    return CURVATURE_Z * noise_quantile(dof) / Z95


def _noise_dof(
    prepared: Sequence[_Prepared],
    noise: NoiseModel,
    slope_variances: np.ndarray,
    slope_weights_squared: np.ndarray,
) -> float:
    """The degrees of freedom the noise model's variances rest on.

    What a slope's variance needs is the noise at the slope's own time scale: R = Var(slope)
    / (γ(0) Σ c²), the variance relative to white noise of the same level, counts the
    points that move together there (1 for white noise, ≈ 2τ/Δt for a wander of time
    constant τ). The pooled N points then hold about N / R independent pieces of that
    noise, and a variance estimated from them is known as well as a χ² with
    ν = N / (DOF_PER_CORRELATION R / 2) degrees of freedom (for an AR(1) wander fitted to
    T seconds, Var(ln V) ≈ 8τ/T, hence ν = T / 4τ = N / 2R)."""
    gamma0 = float(noise.autocovariance[0]) if noise.autocovariance.size else 0.0
    if not prepared or gamma0 <= 0:
        return math.inf
    ratios = slope_variances / np.maximum(gamma0 * slope_weights_squared, 1e-300)
    correlated = max(1.0, float(np.median(ratios)))
    points = sum(p.creep.design.shape[0] for p in prepared)
    from_points = points / (DOF_PER_CORRELATION * correlated / 2)
    # A model can carry the level of white noise from the fast fluctuations to the slow
    # ones, but not that of a slow wander: at a slope's time scale each fit window is
    # about DOF_PER_WINDOW independent pieces of it, however many points it has. The share
    # of the slope's variance that is correlated noise, 1 − 1/R, is what this bounds.
    correlated_share = 1.0 - 1.0 / correlated
    inverse = 1.0 / from_points + correlated_share / (DOF_PER_WINDOW * len(prepared))
    return max(MIN_DOF, 1.0 / inverse)


def _reference(
    holds: Sequence[Hold], prepared: Sequence[_Prepared | AnalysisError], noise: NoiseModel
) -> _Reference:
    """C_0: the baseline of the earliest hold, when it has an unloaded one."""
    if not holds:
        return _Reference(None)
    first = min(range(len(holds)), key=lambda i: holds[i].t_inflate_s)
    p = prepared[first]
    if holds[first].starts_loaded or not isinstance(p, _Prepared):
        return _Reference(None)
    return _Reference(
        p.baseline_m, p.baseline_points, p.baseline_t_s, noise.variance_of_mean(p.baseline_points)
    )


def _finish(
    p: _Prepared,
    covariance: np.ndarray,
    pause_end: tuple[float, float] | None,
    scale: float,
    shared: _Shared,
) -> HoldSplit:
    """The split of one hold, given the covariance of its intercept, slope, ΔC_d and
    quadratic term (scaled by ``scale`` for a hold noisier than the pool), the trend
    (slope, SE) of its pause end, and what all holds share."""
    hold, correction, noise = p.hold, shared.correction, shared.residual_noise
    covariance = covariance * scale
    intercept, slope = (float(v) for v in p.creep.coefficients)
    drift, steps = correction.drift, correction.steps

    def spanned(t0: float, t1: float) -> float:  # variance the drift and steps add over it
        if not steps:  # the usual case: no step to add
            return shared.drift.change_variance(drift, t0, t1)
        between = steps_between(steps, t0, t1)
        return shared.drift.change_variance(drift, t0, t1) + float(
            np.sum(shared.step_variances[between])
        )

    # The plateau moment is found on the bins: to within about a bin width, which moves
    # the extrapolated intercept along the creep line.
    intercept_var = covariance[0, 0] + (slope * shared.width_s) ** 2
    own = p.baseline_m - intercept
    own_var = (
        noise.variance_of_mean(p.baseline_points) * scale
        + intercept_var
        + spanned(p.baseline_t_s, hold.t_plateau_s)
    )
    reference = shared.reference
    if reference.level_m is None:
        drop, drop_var, ref_t = own, own_var, p.baseline_t_s
    else:
        ref_t = reference.t_s
        drop = reference.level_m - intercept
        drop_var = reference.variance_m2 + intercept_var + spanned(reference.t_s, hold.t_plateau_s)
    drained = intercept - p.level_m
    drained_s = p.level_t_s - hold.t_plateau_s
    drained_var = covariance[2, 2] + spanned(hold.t_plateau_s, p.level_t_s)
    drained_se = math.sqrt(max(drained_var, 0.0))
    threshold = CREEP_Z * noise_quantile(shared.dof) / Z95
    creep = bool(drained >= threshold * drained_se and drained >= RESOLUTION_M)
    spacing = (p.fit_end_s - p.fit_start_s) / max(p.fitted_c.size - 1, 1)
    quadratic = float(p.curvature_weights @ p.fitted_c) / spacing**2  # m/s²
    window_s = p.fit_end_s - p.fit_start_s
    # Signed with the slope: negative when the creep slows down.
    curvature = 2 * quadratic * window_s / slope if slope != 0 else math.nan
    curvature_se = math.sqrt(max(covariance[3, 3], 0.0)) / spacing**2
    curvature_z = quadratic / curvature_se if curvature_se > 0 else math.nan
    split = HoldSplit(
        baseline_m=p.baseline_m,
        intercept_m=intercept,
        delta_c_undrained_m=drop,
        slope_m_per_s=slope,
        slope_se_m_per_s=math.sqrt(max(covariance[1, 1], 0.0)),
        delta_c_drained_m=drained,
        creep_detected=creep,
        noise_m=p.noise_m,
        fit_start_s=p.fit_start_s,
        fit_end_s=p.fit_end_s,
        delta_c_undrained_se_m=math.sqrt(max(drop_var, 0.0)),
        reference_m=reference.level_m,
        delta_c_undrained_own_m=own,
        delta_c_undrained_own_se_m=math.sqrt(max(own_var, 0.0)),
        release_level_m=p.level_m,
        drained_s=drained_s,
        delta_c_drained_se_m=drained_se,
        curvature=curvature,
        curvature_z=curvature_z,
        drift_over_hold_m=drift.change_m(hold.t_plateau_s, p.level_t_s),
        undrained_shape_m=-drift.shape_change_m(ref_t, hold.t_plateau_s),
        drained_shape_m=-drift.shape_change_m(hold.t_plateau_s, p.level_t_s),
        noise_dof=shared.dof,
    )
    findings = _flags(p, split, pause_end, scale, steps)
    return _with_findings(split, findings)


def _with_findings(split: HoldSplit, findings: tuple[Flag, ...]) -> HoldSplit:
    return replace(split, findings=findings)


def _trends(
    windows: Sequence[tuple[np.ndarray, np.ndarray] | None], noise: NoiseModel
) -> list[tuple[float, float] | None]:
    """(slope, SE) of the least-squares line through each short (t, C) window, or None
    where the window is None."""
    present = [w for w in windows if w is not None]
    if not present:
        return [None] * len(windows)
    slopes, errors = trend_lines(present, noise)
    found = iter(zip(slopes.tolist(), errors.tolist(), strict=True))
    return [None if w is None else next(found) for w in windows]


def _baselines(
    t_s: np.ndarray,
    circumference_m: np.ndarray,
    windows: Sequence[_FitWindow],
    correction: Correction,
) -> list[tuple[float, int, float] | AnalysisError]:
    """Pre-load level (robust to a spike) of each window, the number of averaged points it
    rests on and their mean time; or the AnalysisError saying why there is none. The
    levels of all windows are found together, as one stacked problem (a few array
    operations for all, where each window alone costs as many). Without BASELINE_S of
    data before the ramp (a simulated curve that starts loading at once), the samples up
    to the ramp start serve."""
    spans = [_between(w.t, -math.inf, w.hold.t_inflate_s - BASELINE_MARGIN_S) for w in windows]
    found: list[tuple[float, int, float] | AnalysisError | None] = [None] * len(windows)
    pending = []
    for i, (window, span) in enumerate(zip(windows, spans, strict=True)):
        if span.stop - span.start < 3:
            found[i] = _attempt(_early_baseline, t_s, circumference_m, window, correction)
        else:
            pending.append(i)
    if pending:
        # The mean of the points near the median: as efficient as the mean, as safe as the
        # median.
        real, values = stacked_rows([windows[i].c[spans[i]] for i in pending])
        _, times = stacked_rows([windows[i].t[spans[i]] for i in pending])
        counts = np.count_nonzero(real, axis=1)
        centre = row_medians(values, real, counts)[:, None]
        limit = np.maximum(BASELINE_OUTLIER * row_robust_scales(values, real, counts), RESOLUTION_M)
        near = real & (np.abs(values - centre) <= limit[:, None])
        points = np.count_nonzero(near, axis=1)
        levels = np.sum(np.where(near, values, 0.0), axis=1) / points
        mean_t = np.sum(np.where(near, times, 0.0), axis=1) / points
        for i, level, count, when in zip(
            pending, levels.tolist(), points.tolist(), mean_t.tolist(), strict=True
        ):
            found[i] = (level, count, when)
    return [f if f is not None else AnalysisError("no baseline") for f in found]


def _early_baseline(
    t_s: np.ndarray, circumference_m: np.ndarray, window: _FitWindow, correction: Correction
) -> tuple[float, int, float]:
    """The median of the raw samples from the baseline window's start to the ramp start."""
    hold = window.hold
    early = slice(*np.searchsorted(t_s, [_window_start_s(hold), hold.t_inflate_s], "right"))
    if early.start >= early.stop:
        raise AnalysisError(f"{window.name}: the recording has no samples before the inflation")
    values = circumference_m[early]
    if correction.active:
        values = values - correction(t_s[early])
    return median(values), 1, float(np.mean(t_s[early]))


def _pause_end(t: np.ndarray, c: np.ndarray, hold: Hold) -> tuple[np.ndarray, np.ndarray] | None:
    """The last BASELINE_S of the deflated pause, when the pause is long enough."""
    start = hold.t_end_s - BASELINE_MARGIN_S - BASELINE_S
    if hold.truncated or start < hold.t_release_s + BASELINE_S:
        return None
    window = _between(t, start, hold.t_end_s - BASELINE_MARGIN_S)
    if window.stop - window.start < 3:
        return None
    return t[window], c[window]


def _significant(trend: tuple[float, float] | None, limit: float) -> bool:
    return trend is not None and abs(trend[0]) > limit and abs(trend[0]) >= CREEP_Z * trend[1]


def _flags(
    p: _Prepared,
    split: HoldSplit,
    pause_end: tuple[float, float] | None,
    scale: float,
    steps: Sequence[Step],
) -> tuple[Flag, ...]:
    """The quality flags of one hold, in plain language."""
    hold, name, i = p.hold, p.name, p.hold.index
    flags: list[Flag] = []
    if hold.truncated:
        flags.append(
            Flag(
                "truncated",
                f"{name}: the recording ends {hold.hold_s:.0f} s into the hold, before its release",
                cycle=i,
                time_s=hold.t_release_s,
            )
        )
    elif hold.hold_s < MIN_HOLD_S:
        flags.append(
            Flag(
                "short_hold",
                f"{name}: the hold lasts {hold.hold_s:.0f} s, shorter than {MIN_HOLD_S:.0f} s",
                cycle=i,
                value=hold.hold_s,
            )
        )
    flags.extend(
        Flag(
            "step",
            f"{name}: the circumference steps {describe(step)} at "
            f"{minutes_seconds(step.time_s)} (a gauge slip or a movement); the step was "
            "taken out before the split",
            cycle=i,
            time_s=step.time_s,
            size_mm=step.size_m * 1e3,
        )
        for step in steps
        if step.kind == "hold" and step.cycle == i
    )
    if _significant(pause_end, DRIFT_LIMIT_M_PER_S) and pause_end is not None and pause_end[0] > 0:
        flags.append(
            Flag(
                "recovery_incomplete",
                f"{name}: the limb is still recovering at the end of the pause (the "
                f"circumference rises at {pause_end[0] * MM_PER_MIN:.2f} mm/min)",
                cycle=i,
                rate_mm_per_min=pause_end[0] * MM_PER_MIN,
            )
        )
    rate = split.drained_slope_m_per_s
    threshold = CREEP_Z * split.quantile / Z95
    if -split.drained_z >= threshold and -split.delta_c_drained_m >= RESOLUTION_M:
        flags.append(
            Flag(
                "rising",
                f"{name}: the circumference rises during the hold ({rate * MM_PER_MIN:+.3f} "
                "mm/min): this is not creep",
                cycle=i,
                rate_mm_per_min=rate * MM_PER_MIN,
            )
        )
    if (
        abs(split.curvature_z) >= _curvature_limit(split.noise_dof)
        and abs(split.curvature) >= CURVATURE_SHARE
    ):
        trend = "slows down" if split.curvature < 0 else "speeds up"
        flags.append(
            Flag(
                "creep_not_linear",
                f"{name}: the creep {trend} markedly (its rate changes by "
                f"{abs(split.curvature):.0%} across the hold); k uses its average rate over "
                "the hold, as the paper does",
                cycle=i,
                value=split.curvature,
            )
        )
    if p.artefacts:
        flags.append(
            Flag(
                "artefacts",
                f"{name}: {p.artefacts} outlying averaged points (motion artefacts?) were left "
                "out of the creep fit",
                cycle=i,
                value=float(p.artefacts),
            )
        )
    if scale > 1.0:
        flags.append(
            Flag(
                "noisier_hold",
                f"{name}: this hold is {math.sqrt(scale):.1f} times noisier than the others; "
                "its uncertainty is its own",
                cycle=i,
                value=math.sqrt(scale),
            )
        )
    return tuple(flags)
