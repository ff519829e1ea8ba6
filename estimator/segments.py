"""The quiet stretches of a test: where the circumference should change only slowly.

Two kinds: the unloaded parts (lead-in, the settled part of each pause, the tail),
from which the gauge's drift is estimated (METHOD.md section 5), and the loaded part
of each hold once its undrained transient is over. Steps (gauge slips) are looked
for in all of them; ramps and transients are left out, because there the
circumference moves fast by itself. A gap in the recording ends a stretch.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from estimator.cycles import Hold

SETTLE_S = 10.0  # after the plateau: the undrained transient (τ ≈ 1.5 s) is over
PAUSE_SETTLE_S = 20.0  # after the release: deflation ramp and the fast recovery are over
MARGIN_S = 1.0  # before an inflation or a release
MIN_SPAN_S = 10.0
GAP_S = 1.0  # consecutive bins further apart than this: a gap in the recording

Kind = Literal["unloaded", "hold"]


@dataclass(frozen=True)
class Span:
    """Bins [start, stop) of one quiet stretch; ``cycle`` is the hold it lies in (kind
    "hold") or the hold that precedes it (None before the first)."""

    start: int
    stop: int
    kind: Kind
    cycle: int | None

    @property
    def bins(self) -> slice:
        return slice(self.start, self.stop)


def quiet_spans(t: np.ndarray, holds: Sequence[Hold]) -> list[Span]:
    """The quiet stretches of the bin times ``t`` around ``holds``, in time order, split at
    gaps, each at least MIN_SPAN_S long."""
    if t.size == 0:
        return []
    ordered = sorted(holds, key=lambda h: h.t_inflate_s)
    windows: list[tuple[float, float, Kind, int | None]] = []
    previous_end, previous = float(t[0]), None
    for hold in ordered:
        if not hold.starts_loaded:
            windows.append((previous_end, hold.t_inflate_s - MARGIN_S, "unloaded", previous))
        windows.append(
            (hold.t_plateau_s + SETTLE_S, hold.t_release_s - MARGIN_S, "hold", hold.index)
        )
        previous_end, previous = hold.t_release_s + PAUSE_SETTLE_S, hold.index
    if not ordered or not ordered[-1].truncated:
        windows.append((previous_end, float(t[-1]) + 1.0, "unloaded", previous))
    gaps = (np.flatnonzero(np.diff(t) > GAP_S) + 1).tolist()  # first bin after each gap
    bounds = np.searchsorted(t, [(low, high) for low, high, _, _ in windows]).tolist()
    times = t.tolist()  # plain floats: a few lookups per window
    spans = []
    for (start, stop), (_, _, kind, cycle) in zip(bounds, windows, strict=True):
        inner = gaps[bisect_right(gaps, start) : bisect_left(gaps, stop)]
        for a, b in zip([start, *inner], [*inner, stop], strict=True):
            if b - a >= 3 and times[b - 1] - times[a] >= MIN_SPAN_S:
                spans.append(Span(a, b, kind, cycle))
    return spans


def longest_gaps_s(t: np.ndarray, low_s: np.ndarray, high_s: np.ndarray) -> np.ndarray:
    """For each interval [low_s, high_s]: the longest interval without a bin that overlaps
    it, whole (a recording that starts or ends inside it counts from or to its end). All
    intervals at once, as one padded gather of the steps between bins."""
    low, high = np.asarray(low_s, dtype=float), np.asarray(high_s, dtype=float)
    if t.size < 2:
        return np.asarray(np.maximum(0.0, high - low))
    start, stop = np.searchsorted(t, low), np.searchsorted(t, high)
    # The bins from the last one before each interval to the first one after it.
    first, end = np.maximum(start - 1, 0), np.minimum(stop + 1, t.size)
    counts = np.maximum(end - first - 1, 0)  # steps between those bins
    index = first[:, None] + np.arange(max(int(counts.max(initial=0)), 1))
    real = index < (first + counts)[:, None]
    index = np.minimum(index, t.size - 2)
    before, after = t[index], t[index + 1]
    overlapping = real & (after > low[:, None]) & (before < high[:, None])
    inner = np.max(np.where(overlapping, after - before, 0.0), axis=1)
    edges = np.maximum(
        np.maximum(t[np.minimum(first, t.size - 1)] - low, 0.0),
        np.maximum(high - t[np.maximum(end - 1, 0)], 0.0),
    )
    return np.asarray(np.where(counts >= 1, np.maximum(inner, edges), np.maximum(0.0, high - low)))
