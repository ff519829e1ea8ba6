"""Finding the inflation cycles of a chamber test.

With a pressure channel each hold is read from the pressure itself: inflation
ramp, plateau, release and the deflated pause that follows. Without one, the
holds are found from the circumference alone, as fast drops (inflation) each
followed by a fast recovery (release), and their pressures are taken from the
protocol in order. Both work on 0.5-s bin means; the circumference path also
median-filters them so that the pulse wave and motion spikes cannot pass for
a cycle.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from estimator.errors import AnalysisError
from estimator.recording import Recording
from estimator.regression import median, robust_scale, running_medians
from estimator.units import PA_PER_MMHG

DEFAULT_PRESSURES_MMHG = (50.0, 80.0, 100.0, 120.0)
INFLATED_PA = 10.0 * PA_PER_MMHG  # the chamber counts as inflated above this
MIN_INFLATION_S = 10.0  # shorter pressure or circumference excursions are not holds
MERGE_GAP_S = 3.0  # a dip shorter than this does not end a hold
PLATEAU_TOLERANCE = 0.05  # plateau: within 5 % of the hold level (at least 2 mmHg)
SPIKE_FILTER_S = 3.5  # median window: longer than any motion spike or pulse period
STEP_WINDOW_S = 10.0  # a ramp and its undrained transient fit within this
STEP_FRACTION = 0.15  # a drop (recovery) is at least this share of the largest drop (recovery)
STEP_NOISE_FACTOR = 8.0  # ... and this many robust noise scales


@dataclass(frozen=True)
class Hold:
    """One inflation cycle: times in s from the start of the recording, pressure in Pa.

    ``t_inflate_s`` ramp start, ``t_plateau_s`` plateau reached, ``t_release_s``
    deflation starts, ``t_end_s`` end of the deflated pause (next inflation or end
    of the recording). ``truncated`` is true when the recording ends before the hold
    is released, ``starts_loaded`` when it begins after the inflation (no unloaded
    sample before the plateau).
    """

    index: int
    pressure_pa: float
    t_inflate_s: float
    t_plateau_s: float
    t_release_s: float
    t_end_s: float
    truncated: bool = False
    starts_loaded: bool = False

    @property
    def pressure_mmhg(self) -> float:
        return self.pressure_pa / PA_PER_MMHG

    @property
    def hold_s(self) -> float:
        return self.t_release_s - self.t_plateau_s


def detect_holds(
    recording: Recording, *, pressures_mmhg: Sequence[float] = DEFAULT_PRESSURES_MMHG
) -> list[Hold]:
    """The holds of ``recording``, in time order; AnalysisError when there are none, or
    (without a pressure channel) more than ``pressures_mmhg`` lists."""
    if recording.samples < 2:
        raise AnalysisError("the recording has fewer than two samples: no cycle to analyse")
    bins = recording.binned  # shared with the splitting of the holds: binned once
    t = bins.t_s
    if bins.pressure_pa is not None:
        p = bins.pressure_pa
        windows = _windows_from_pressure(t, p)
        pressures = [median(p[w.plateau : w.release + 1]) for w in windows]
        source = "in the pressure channel (no hold above 10 mmHg for at least 10 s)"
    else:
        windows = _windows_from_circumference(t, bins.circumference_m, bins.width_s)
        if len(windows) > len(pressures_mmhg):
            raise AnalysisError(
                f"found {len(windows)} holds in the circumference signal but the protocol "
                f"lists only {len(pressures_mmhg)} pressures "
                f"({', '.join(f'{p:g}' for p in pressures_mmhg)} mmHg); "
                "give one pressure per hold"
            )
        pressures = [p * PA_PER_MMHG for p in pressures_mmhg[: len(windows)]]
        source = "in the circumference signal (no fast drop followed by a recovery)"
    if not windows:
        raise AnalysisError(f"no inflation cycle found {source}")
    ends = [w.inflate for w in windows[1:]] + [t.size - 1]
    return [
        Hold(
            index=i,
            pressure_pa=pressures[i],
            t_inflate_s=float(t[w.inflate]),
            t_plateau_s=float(t[w.plateau]),
            t_release_s=float(t[w.release]),
            t_end_s=float(t[end]),
            truncated=w.truncated,
            starts_loaded=w.starts_loaded,
        )
        for i, (w, end) in enumerate(zip(windows, ends, strict=True))
    ]


@dataclass(frozen=True)
class _Window:
    """Bin indices of one hold."""

    inflate: int
    plateau: int
    release: int
    truncated: bool
    starts_loaded: bool = False


def _windows_from_pressure(t: np.ndarray, p: np.ndarray) -> list[_Window]:
    inflated = p > INFLATED_PA
    runs = _long_runs(t, inflated)
    rest = p[~inflated]
    base = median(rest) if rest.size else 0.0
    windows = []
    for start, stop in runs:
        level = median(p[start:stop])
        tolerance = max(2.0 * PA_PER_MMHG, PLATEAU_TOLERANCE * (level - base))
        on = start + np.flatnonzero(p[start:stop] >= level - tolerance)
        below = np.flatnonzero(p[: on[0]] <= base + PLATEAU_TOLERANCE * (level - base))
        windows.append(
            _Window(
                inflate=int(below[-1]) if below.size else 0,
                plateau=int(on[0]),
                release=int(on[-1]),
                truncated=stop == p.size,
                starts_loaded=below.size == 0,
            )
        )
    return windows


def _long_runs(t: np.ndarray, mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the true runs of ``mask``, joined across gaps shorter than
    MERGE_GAP_S and kept when they last at least MIN_INFLATION_S."""
    starts, stops = _runs(mask)
    if starts.size == 0:
        return []
    gaps = t[starts[1:]] - t[stops[:-1] - 1]
    keep = np.concatenate([[True], gaps >= MERGE_GAP_S])
    starts = starts[keep]
    stops = np.concatenate([stops[:-1][keep[1:]], stops[-1:]])
    long = t[stops - 1] - t[starts] >= MIN_INFLATION_S
    return list(zip(starts[long].tolist(), stops[long].tolist(), strict=True))


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def _windows_from_circumference(t: np.ndarray, c: np.ndarray, width: float) -> list[_Window]:
    lag = max(1, round(STEP_WINDOW_S / width))
    if c.size <= 2 * lag:
        return []
    smooth = running_medians(c, 2 * round(SPIKE_FILTER_S / width / 2) + 1)
    step = smooth[lag:] - smooth[:-lag]  # change over the next STEP_WINDOW_S
    noise = robust_scale(step)
    floor = STEP_NOISE_FACTOR * noise
    fall = max(-STEP_FRACTION * float(np.min(step)), floor)
    rise = max(STEP_FRACTION * float(np.max(step)), floor)
    if min(fall, rise) <= 0:
        return []
    drops = _step_events(t, step, step < -fall, np.argmin)
    rises = _step_events(t, step, step > rise, np.argmax)
    windows = []
    if rises.size and (drops.size == 0 or rises[0] < drops[0]):
        # A recovery before any drop: the recording starts during a hold.
        release, _ = _step_times(smooth, int(rises[0]), lag, falling=False)
        windows.append(_Window(0, 0, max(release, 1), False, starts_loaded=True))
    for n, drop in enumerate(drops):
        following = rises[rises > drop]
        next_drop = drops[n + 1] if n + 1 < len(drops) else c.size
        inflate, plateau = _step_times(smooth, drop, lag, falling=True)
        if following.size and following[0] < next_drop:
            release, _ = _step_times(smooth, int(following[0]), lag, falling=False)
            windows.append(_Window(inflate, plateau, max(release, plateau + 1), False))
        elif n + 1 == len(drops):
            windows.append(_Window(inflate, plateau, c.size - 1, True))
        else:
            raise AnalysisError(
                f"the circumference drop at {t[drop]:.0f} s is not followed by a recovery "
                f"before the next drop at {t[next_drop]:.0f} s: the cycles cannot be told "
                "apart without a pressure channel"
            )
    return [w for w in windows if t[w.release] - t[w.plateau] >= MIN_INFLATION_S or w.truncated]


def _step_events(
    t: np.ndarray,
    step: np.ndarray,
    mask: np.ndarray,
    extreme: Callable[[np.ndarray], Any],
) -> np.ndarray:
    """One bin per step event: where the windowed change is most extreme."""
    starts, stops = _runs(mask)
    return np.array(
        [a + int(extreme(step[a:z])) for a, z in zip(starts, stops, strict=True)], dtype=np.intp
    )


def _step_times(smooth: np.ndarray, at: int, lag: int, *, falling: bool) -> tuple[int, int]:
    """The bins where the step whose steepest ``lag``-window starts at ``at`` first passes
    5 % and 90 % of its size, measured between the levels half a window either side."""
    first = max(0, at - lag // 2)
    segment = smooth[first : min(smooth.size, at + lag + lag // 2 + 1)]
    sign = -1.0 if falling else 1.0
    progress = sign * (segment - segment[0]) / (sign * (segment[-1] - segment[0]))
    return first + int(np.argmax(progress >= 0.05)), first + int(np.argmax(progress >= 0.9))
