"""Steps in the circumference: gauge slips and limb movements, found and measured.

A slip shifts every later sample by the same amount. Inside a hold a 0.3-mm step
tilts the creep line by about 1.5 × 0.3 mm / the fit window (a third of a typical
creep at 50 mmHg), and under the paper's convention (drops measured from the start
of the test) it shifts every later cycle's undrained drop. So steps are looked for
in every quiet stretch (segments.py), measured, and subtracted from everything
after them.

Detection: the difference D(i) between the medians of the STEP_WINDOW_S after and
before bin i stands out where the level jumps; the creep's own slope (and its slow
change) is taken out by a running median of D over STEP_TREND_S. A step is where
|D| exceeds STEP_Z robust scales of D pooled over the recording (one gauge, one
noise), and at least STEP_FLOOR_M. Its size is then fitted, with a line, over
STEP_FIT_S either side (a robust fit, so a nearby motion spike cannot move it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from estimator.regression import (
    NoiseModel,
    quadratic_forms,
    robust_fits,
    robust_scale,
    row_medians,
    running_medians,
    stacked_rows,
)
from estimator.segments import Span

STEP_WINDOW_S = 5.0
STEP_TREND_S = 30.0
STEP_Z = 7.0
STEP_FLOOR_M = 0.1e-3  # below any step that would matter (a sixth of a typical creep's tilt)
STEP_FIT_S = 20.0
RESOLUTION_M = 1e-6
QUIET_M_PER_S = 1e-3 / 60  # an unloaded stretch changing faster is recovering, not quiet


@dataclass(frozen=True)
class Step:
    """A step of ``size_m`` (positive: the circumference jumps up) between two bins, at
    ``time_s``; ``kind`` and ``cycle`` say in which quiet stretch it was found. ``bins``
    and ``weights`` give its size as a linear function of the bins around it (for its
    variance under the noise model)."""

    time_s: float
    size_m: float
    kind: str
    cycle: int | None
    bins: slice
    weights: np.ndarray


def detect_steps(t: np.ndarray, c: np.ndarray, spans: Sequence[Span], width: float) -> list[Step]:
    """The steps in the bin means (t, c) inside ``spans`` (bin width ``width`` s)."""
    half = max(1, round(STEP_WINDOW_S / width / 2))
    usable = [s for s in spans if s.stop - s.start > 4 * half + 4]
    if not usable:
        return []
    # Each stretch less its least-squares quadratic (the creep's or the drift's own slope,
    # and the slowing of a creep or of a recovery after release), so that what is left is
    # noise and the steps (the medians below keep a spike from mattering), all at once.
    real, values = stacked_rows([c[s.bins] for s in usable])
    _, times = stacked_rows([t[s.bins] for s in usable])
    design = _quadratic(times, real)
    columns = np.swapaxes(design, 1, 2)  # matrix products: einsum's loops cost more here
    coefficients = np.linalg.solve(columns @ design, columns @ values[..., None])
    r = np.where(real, values - (design @ coefficients)[..., 0], 0.0)
    halves = np.array([0.5 * float(t[s.stop - 1] - t[s.start]) for s in usable])
    slopes = np.abs(coefficients[:, 1, 0]) / halves  # the quadratic's τ is over the half-length
    # All stretches at once, stacked and zero-padded: the padding never enters a window
    # that D uses (its medians end h bins inside each stretch).
    counts = np.count_nonzero(real, axis=1)
    smooth = running_medians(r, 2 * half + 1)
    # D at bin i (a step between i − 1 and i): the median over [i, i + 2h] minus the one
    # over [i − 2h − 1, i − 1].
    n = r.shape[1]
    d = np.zeros_like(r)
    d[:, 2 * half + 1 : n - 2 * half] = (
        smooth[:, 3 * half + 1 : n - half] - smooth[:, half : n - 3 * half - 1]
    )
    index = np.arange(n)
    inside = (index >= 2 * half + 1) & (index[None, :] < (counts - 2 * half)[:, None])
    d -= row_medians(d, inside, np.maximum(np.count_nonzero(inside, axis=1), 1))[:, None]
    d = np.where(inside, d, 0.0)
    # Stretches of a limb still recovering after a release are left out: no step can be told
    # there.
    quiet = np.array([s.kind == "hold" for s in usable]) | (slopes <= QUIET_M_PER_S)
    scale = robust_scale(d[inside & quiet[:, None]])
    threshold = max(STEP_Z * scale, STEP_FLOOR_M)
    candidates: list[tuple[Span, int]] = []
    for row in np.flatnonzero(quiet & np.any(np.abs(d) > threshold, axis=1)):
        span = usable[row]
        residuals = r[row, : counts[row]]
        candidates.extend(
            (span, span.start + _located(residuals, peak, half))
            for peak in _peaks(np.abs(d[row]), threshold, 2 * half + 1)
        )
    return _measured(t, c, candidates, width)


def _quadratic(t: np.ndarray, real: np.ndarray) -> np.ndarray:
    """[1, τ, τ²] of each stacked stretch, τ the time from its middle over its half-length;
    zero rows on the padding."""
    first = t[:, :1]
    last = np.max(np.where(real, t, -np.inf), axis=1, keepdims=True)
    tau = np.where(real, (t - 0.5 * (first + last)) / np.maximum(0.5 * (last - first), 1e-9), 0.0)
    design = np.empty((*tau.shape, 3))
    design[..., 0], design[..., 1] = real, tau  # filled in place: no stack, no masked copy
    np.multiply(tau, tau, out=design[..., 2])
    return design


def _located(r: np.ndarray, peak: int, half: int) -> int:
    """Where, within ``half`` bins of ``peak``, the step lies: the split of the residuals
    ``r`` whose two sides' means (over up to 4·half bins each) differ most. A median
    difference stays flat while fewer than half its window is past the step; a mean
    difference peaks sharply where the step is."""
    reach = 4 * half
    best, where = -1.0, peak
    for j in range(max(1, peak - half), min(r.size - 1, peak + half) + 1):
        left, right = r[max(0, j - reach) : j], r[j : j + reach]
        difference = abs(float(np.mean(right)) - float(np.mean(left)))
        if difference > best:
            best, where = difference, j
    return where


def _peaks(magnitude: np.ndarray, threshold: float, separation: int) -> list[int]:
    """The highest point of each run above ``threshold``; of two peaks closer than
    ``separation`` only the higher (one step widens D over a whole window)."""
    above = np.concatenate([[False], magnitude > threshold, [False]])
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    peaks: list[int] = []
    for start, stop in zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True):
        peak = start + int(np.argmax(magnitude[start:stop]))
        if peaks and peak - peaks[-1] < separation:
            if magnitude[peak] > magnitude[peaks[-1]]:
                peaks[-1] = peak
            continue
        peaks.append(peak)
    return peaks


def _measured(
    t: np.ndarray, c: np.ndarray, candidates: list[tuple[Span, int]], width: float
) -> list[Step]:
    """Each candidate's size from a robust fit of level, slope and step over STEP_FIT_S
    either side of it (within its span and short of its neighbours), all fits at once."""
    if not candidates:
        return []
    reach = max(4, round(STEP_FIT_S / width))
    designs, ys, windows = [], [], []
    for n, (span, at) in enumerate(candidates):
        low, high = max(span.start, at - reach), min(span.stop, at + reach)
        if n > 0 and candidates[n - 1][0] is span:
            low = max(low, (candidates[n - 1][1] + at) // 2)
        if n + 1 < len(candidates) and candidates[n + 1][0] is span:
            high = min(high, (candidates[n + 1][1] + at + 1) // 2)
        window = slice(low, high)
        tw = t[window]
        designs.append(np.column_stack([np.ones(tw.size), tw - t[at], (tw >= t[at]) * 1.0]))
        ys.append(c[window])
        windows.append(window)
    fits = robust_fits(designs, ys, min_scale=RESOLUTION_M)
    steps = []
    for (span, at), window, design, fit in zip(candidates, windows, designs, fits, strict=True):
        weights = np.linalg.pinv(design)[2]  # the least-squares step size's weights
        steps.append(
            Step(
                time_s=0.5 * float(t[at - 1] + t[at]),
                size_m=float(fit.coefficients[2]),
                kind=span.kind,
                cycle=span.cycle,
                bins=window,
                weights=weights,
            )
        )
    return steps


def step_variances(steps: Sequence[Step], noise: NoiseModel) -> np.ndarray:
    """The variance of each step's size under ``noise`` (as a least-squares estimate)."""
    if not steps:
        return np.zeros(0)
    n = max(s.weights.size for s in steps)
    rows = np.zeros((len(steps), 1, n))
    for row, step in zip(rows, steps, strict=True):
        row[0, : step.weights.size] = step.weights
    return quadratic_forms(rows, noise)[:, 0, 0]


def cumulative_steps(steps: Sequence[Step], t: np.ndarray) -> np.ndarray:
    """Σ size over the steps at or before each time of ``t``: what the slips added."""
    if not steps:
        return np.zeros_like(t)
    times = np.array([s.time_s for s in steps])
    order = np.argsort(times)
    totals = np.concatenate([[0.0], np.cumsum(np.array([s.size_m for s in steps])[order])])
    return totals[np.searchsorted(times[order], t, side="right")]


def steps_between(steps: Sequence[Step], low_s: float, high_s: float) -> list[int]:
    """Indices of the steps with low_s < time ≤ high_s."""
    return [i for i, s in enumerate(steps) if low_s < s.time_s <= high_s]


def describe(step: Step) -> str:
    """``"0.52 mm up"``."""
    direction = "up" if step.size_m > 0 else "down"
    return f"{abs(step.size_m) * 1e3:.2f} mm {direction}"
