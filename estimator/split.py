"""Splitting a hold into its undrained drop and its drained creep (METHOD.md section 5).

A robust straight line is fitted to C(t) over the later part of the hold, once
the fast undrained transient has died out, and extrapolated back to the
moment the plateau was reached: the pre-load baseline minus that intercept is
the undrained drop ΔC_u, and −slope × hold duration is the drained change
ΔC_d. Standard errors come from the sandwich of the robust fit under an
autoregressive model of the residuals (regression.py), because pulse and
gauge noise are correlated in time; ``split_holds`` pools that model over all
holds of a recording, which makes the standard errors much steadier, and gives
back to it the slow noise that the fitted lines absorbed. The recording is
averaged into bins once for all holds, and the creep lines, their sandwich
covariances and the short drift lines of all holds are computed together, as
one stacked problem each (regression.py): what costs is the number of array
operations, not their length.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal.windows import tukey

from estimator.binning import bin_means, bin_width_s
from estimator.cycles import Hold
from estimator.errors import AnalysisError
from estimator.recording import BinnedRecording
from estimator.regression import (
    TUKEY_C,
    NoiseModel,
    RobustFit,
    covariances,
    line_absorption,
    median,
    noise_model,
    restore_absorbed,
    robust_fits,
    robust_scale,
    row_medians,
    row_robust_scales,
    stacked_rows,
    trend_lines,
)

TRANSIENT_S = 20.0  # the undrained transient lasts a few seconds; skip at least this much
TRANSIENT_FRACTION = 0.2  # ... or this share of a long hold
RELEASE_MARGIN_S = 1.0  # stop the fit before the deflation ramp
MIN_FIT_S = 20.0
MIN_FIT_BINS = 10
BASELINE_S = 15.0  # pre-load window, ending BASELINE_MARGIN_S before the ramp
BASELINE_MARGIN_S = 1.0
CORRELATION_S = 10.0  # residual correlation modelled this far apart (pulse, wander, breathing)
MIN_CORRELATION_S = 3.0  # ... and at least this far, even where the fit residuals hide it
TAPER = 0.5  # share of the creep fit window in cosine fade-in and fade-out
CREEP_Z = 3.5  # |slope| / SE needed to call a slope creep (the SE itself is estimated)
MIN_HOLD_S = 60.0
ARTEFACT_WINDOW_S = 5.0  # an artefact stands out from the residuals this long around it
NOISE_SAMPLES = 1024
BASELINE_OUTLIER = 4.0  # robust scales from the median: beyond, a baseline point is a spike
RESOLUTION_M = 1e-6  # below any strain gauge's resolution: never an outlier
DRIFT_LIMIT_M_PER_S = 0.5e-3 / 60.0  # 0.5 mm/min
MM_PER_MIN = 1e3 * 60.0


@dataclass(frozen=True)
class HoldSplit:
    """The undrained/drained split of one hold; lengths in m, times in s.

    ``delta_c_undrained_m`` = baseline − intercept (positive for a drop);
    ``slope_m_per_s`` is negative while squeezing; ``delta_c_drained_m`` =
    −slope × hold duration (positive for a further decrease); ``noise_m`` is the
    robust scale of the raw samples about the creep line.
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
    flags: tuple[str, ...]
    delta_c_undrained_se_m: float = 0.0

    @property
    def creep_z(self) -> float:
        """slope / SE: how many standard errors the creep slope is from zero."""
        if self.slope_se_m_per_s > 0:
            return self.slope_m_per_s / self.slope_se_m_per_s
        return -math.inf if self.slope_m_per_s < 0 else 0.0


def split_hold(t_s: np.ndarray, circumference_m: np.ndarray, hold: Hold) -> HoldSplit:
    """Split ``hold`` of the curve C(t) (METHOD.md section 5); AnalysisError when too little
    of the hold remains after the transient or there is no baseline before inflation."""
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
) -> list[HoldSplit | AnalysisError]:
    """Split every hold of one recording, with the noise model pooled over all of them (one
    gauge, one noise process: far steadier standard errors than hold by hold). Each entry
    is the split, or the AnalysisError that says why that hold cannot be split. ``bins``,
    the recording's bin means (``Recording.binned``) when they are known, spares binning
    the circumference again."""
    # Each step runs over the holds still standing; a hold that fails a step keeps its error.
    if bins is None:
        width = bin_width_s(t_s)
        binned = _binned_span(t_s, circumference_m, holds, width)
    else:
        width, binned = bins.width_s, (bins.t_s, bins.circumference_m)
    windows = [_attempt(_fit_window, binned, hold) for hold in holds]
    fit_windows = [w for w in windows if isinstance(w, _FitWindow)]
    creeps = _creep_fits(fit_windows)
    lines = iter(
        zip(
            creeps,
            _raw_noise(t_s, circumference_m, fit_windows, creeps),
            _baselines(t_s, circumference_m, fit_windows),
            strict=True,
        )
    )
    prepared = [
        w if isinstance(w, AnalysisError) else _attempt(_prepare, w, *next(lines), width)
        for w in windows
    ]
    fitted = [p for p in prepared if isinstance(p, _Prepared)]
    psi_noise, residual_noise = _noise_models(fitted)
    sandwiches = iter(covariances([p.creep for p in fitted], psi_noise) if fitted else ())
    trends = iter(_trends([w for p in fitted for w in (p.drift, p.pause_end)], residual_noise))
    return [
        p
        if isinstance(p, AnalysisError)
        else _finish(p, next(sandwiches), next(trends), next(trends), residual_noise)
        for p in prepared
    ]


def _attempt(action, *args):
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
    creep: RobustFit
    baseline_m: float
    baseline_points: int
    drift: tuple[np.ndarray, np.ndarray] | None  # (t, C) before inflation
    pause_end: tuple[np.ndarray, np.ndarray] | None  # (t, C) at the end of the pause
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
    fitted_c: np.ndarray
    fit_start_s: float
    fit_end_s: float


def _fit_window(binned, hold: Hold) -> _FitWindow:
    """The window of ``hold`` in the bin means ``binned`` = (t, C) and its creep-fit part."""
    name = f"cycle {hold.index + 1} ({hold.pressure_mmhg:.0f} mmHg)"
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
    return _FitWindow(hold, name, t, c, design, c[in_fit], fit_start, fit_end)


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


def _raw_noise(t_s, circumference_m, windows: Sequence[_FitWindow], creeps) -> list[float]:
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
    line = coefficients[:, :1] + coefficients[:, 1:] * (t_s[index] - plateau)
    return row_robust_scales(circumference_m[index] - line, real, counts).tolist()


def _prepare(
    window: _FitWindow, creep: RobustFit, noise_m: float, baseline, width: float
) -> _Prepared:
    """The fits of one hold from its window, its creep line, the raw noise scale about that
    line and its baseline (``_baselines``: level, points, drift window; or the error)."""
    if isinstance(baseline, AnalysisError):
        raise baseline
    hold, t, c = window.hold, window.t, window.c
    level, points, drift = baseline
    return _Prepared(
        hold=hold,
        creep=creep,
        baseline_m=level,
        baseline_points=points,
        drift=drift,
        pause_end=_pause_end(t, c, hold),
        noise_m=noise_m,
        fit_start_s=window.fit_start_s,
        fit_end_s=window.fit_end_s,
        lags=math.ceil(CORRELATION_S / width),
        least_lags=math.ceil(MIN_CORRELATION_S / width),
        artefacts=_artefacts(creep, width),
    )


def _artefacts(fit: RobustFit, width: float) -> int:
    """How many of the points the fit left out stand out from their neighbours, as motion
    artefacts do. Points that a smooth curvature of the creep leaves far from the straight
    line (a noise-free curve's residual scale is tiny) follow their neighbours: not counted."""
    if not fit.rejected:
        return 0
    size = 2 * round(ARTEFACT_WINDOW_S / width / 2) + 1
    departure = fit.residuals - median_filter(fit.residuals, size=size, mode="nearest")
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
    weights = tukey(points, TAPER)
    weights.flags.writeable = False
    return weights


def _noise_models(prepared: Sequence[_Prepared]) -> tuple[NoiseModel, NoiseModel]:
    """AR models of the creep fits' ψ(e) (for the sandwich) and of their residuals (for the
    baseline), pooled over the holds."""
    lags = max((p.lags for p in prepared), default=0)
    least = max((p.least_lags for p in prepared), default=0)
    kernels = [_absorption(p.creep.design.shape[0], lags + 1) for p in prepared]
    psi = noise_model([p.creep.psi for p in prepared], lags, least)
    residuals = noise_model([p.creep.kept_residuals for p in prepared], lags, least)
    return restore_absorbed(psi, kernels), restore_absorbed(residuals, kernels)


def _finish(p: _Prepared, covariance, drift, pause_end, residual_noise: NoiseModel) -> HoldSplit:
    """The split of one hold, given the sandwich covariance of its creep line and the
    trends (slope, SE) of its drift and pause-end windows (None where there is none)."""
    intercept, slope = (float(v) for v in p.creep.coefficients)
    slope_se = math.sqrt(covariance[1, 1])
    hold = p.hold
    return HoldSplit(
        baseline_m=p.baseline_m,
        intercept_m=intercept,
        delta_c_undrained_m=p.baseline_m - intercept,
        slope_m_per_s=slope,
        slope_se_m_per_s=slope_se,
        delta_c_drained_m=-slope * hold.hold_s,
        creep_detected=bool(-slope >= CREEP_Z * slope_se and -slope * hold.hold_s >= RESOLUTION_M),
        noise_m=p.noise_m,
        fit_start_s=p.fit_start_s,
        fit_end_s=p.fit_end_s,
        flags=_flags(
            hold,
            slope,
            slope_se,
            drift,
            p.artefacts,
            pause_end,
        ),
        delta_c_undrained_se_m=math.sqrt(
            residual_noise.variance_of_mean(p.baseline_points) + covariance[0, 0]
        ),
    )


def _trends(windows, noise: NoiseModel) -> list[tuple[float, float] | None]:
    """(slope, SE) of the least-squares line through each short (t, C) window, or None
    where the window is None."""
    present = [w for w in windows if w is not None]
    if not present:
        return [None] * len(windows)
    slopes, errors = trend_lines(present, noise)
    found = iter(zip(slopes.tolist(), errors.tolist(), strict=True))
    return [None if w is None else next(found) for w in windows]


def _baselines(t_s, circumference_m, windows: Sequence[_FitWindow]) -> list:
    """Pre-load level (robust to a spike) of each window, the number of averaged points it
    rests on, and the window before inflation (for the drift); or the AnalysisError saying
    why there is none. The levels of all windows are found together, as one stacked problem
    (a few array operations for all, where each window alone costs as many). Without
    BASELINE_S of data before the ramp (a simulated curve that starts loading at once), the
    samples up to the ramp start serve."""
    spans = [_between(w.t, -math.inf, w.hold.t_inflate_s - BASELINE_MARGIN_S) for w in windows]
    found: list = [None] * len(windows)
    pending = []
    for i, (window, span) in enumerate(zip(windows, spans, strict=True)):
        if span.stop - span.start < 3:
            found[i] = _attempt(_early_baseline, t_s, circumference_m, window)
        else:
            pending.append(i)
    if not pending:
        return found
    # The mean of the points near the median: as efficient as the mean, as safe as the median.
    real, values = stacked_rows([windows[i].c[spans[i]] for i in pending])
    counts = np.count_nonzero(real, axis=1)
    centre = row_medians(values, real, counts)[:, None]
    limit = np.maximum(BASELINE_OUTLIER * row_robust_scales(values, real, counts), RESOLUTION_M)
    near = real & (np.abs(values - centre) <= limit[:, None])
    points = np.count_nonzero(near, axis=1)
    levels = np.sum(np.where(near, values, 0.0), axis=1) / points
    for i, level, count in zip(pending, levels.tolist(), points.tolist(), strict=True):
        found[i] = (level, count, (windows[i].t[spans[i]], windows[i].c[spans[i]]))
    return found


def _early_baseline(t_s, circumference_m, window: _FitWindow) -> tuple[float, int, None]:
    """The median of the raw samples from the baseline window's start to the ramp start."""
    hold = window.hold
    early = slice(*np.searchsorted(t_s, [_window_start_s(hold), hold.t_inflate_s], "right"))
    if early.start >= early.stop:
        raise AnalysisError(f"{window.name}: the recording has no samples before the inflation")
    return median(circumference_m[early]), 1, None


def _pause_end(t, c, hold) -> tuple[np.ndarray, np.ndarray] | None:
    """The last BASELINE_S of the deflated pause, when the pause is long enough."""
    start = hold.t_end_s - BASELINE_MARGIN_S - BASELINE_S
    if hold.truncated or start < hold.t_release_s + BASELINE_S:
        return None
    window = _between(t, start, hold.t_end_s - BASELINE_MARGIN_S)
    if window.stop - window.start < 3:
        return None
    return t[window], c[window]


def _significant(trend, limit: float) -> bool:
    return trend is not None and abs(trend[0]) > limit and abs(trend[0]) >= CREEP_Z * trend[1]


def _flags(hold, slope, slope_se, drift, artefacts, pause_end) -> tuple[str, ...]:
    """Plain-language quality flags of one hold."""
    flags = []
    if hold.truncated:
        flags.append(f"last cycle truncated: the recording ends {hold.hold_s:.0f} s into the hold")
    elif hold.hold_s < MIN_HOLD_S:
        flags.append(f"hold shorter than {MIN_HOLD_S:.0f} s ({hold.hold_s:.0f} s)")
    if _significant(drift, DRIFT_LIMIT_M_PER_S):
        flags.append(
            f"drift before inflation exceeds 0.5 mm/min ({drift[0] * MM_PER_MIN:+.2f} mm/min)"
        )
    if _significant(pause_end, DRIFT_LIMIT_M_PER_S) and pause_end[0] > 0:
        flags.append(
            "recovery after release incomplete: the circumference still rises at "
            f"{pause_end[0] * MM_PER_MIN:.2f} mm/min at the end of the pause"
        )
    if slope >= CREEP_Z * slope_se and slope * hold.hold_s >= RESOLUTION_M:
        flags.append(
            f"circumference rises during the hold ({slope * MM_PER_MIN:+.3f} mm/min): not creep"
        )
    if artefacts:
        flags.append(
            f"{artefacts} outlying averaged points (motion artefacts?) left out of the fit"
        )
    return tuple(flags)
