"""Time-bin averaging: the one pass over the raw samples that later steps build on.

Averaging into short bins (about 0.5 s) tames gauge noise and isolated spikes
and makes every later step cost the same from 5 Hz to 1 kHz, while keeping
far more time resolution than the ramps (~5 s) and holds (≥ 60 s) need. A bin
holds a whole number of samples: bins of alternately two and three samples (5
Hz into 0.5 s) would beat with the ~1 Hz pulse into a slow, creep-like ripple.
"""

from __future__ import annotations

import numpy as np

BIN_WIDTH_S = 0.5
SPACING_SAMPLES = 1024  # enough to know the sample spacing


def sample_spacing_s(t_s: np.ndarray) -> float:
    """Median of at most SPACING_SAMPLES steps between neighbours, evenly spread over the
    recording: robust to the few pauses between joined blocks, and cheap at any length."""
    if t_s.size < 2:
        return 0.0
    stride = max(1, (t_s.size - 1) // SPACING_SAMPLES)
    return float(np.median(t_s[1::stride] - t_s[:-1:stride]))


def bin_width_s(t_s: np.ndarray, spacing_s: float | None = None) -> float:
    """The whole number of sample spacings closest to BIN_WIDTH_S (at least one);
    ``spacing_s``, when the caller knows it already, spares measuring it again."""
    spacing = sample_spacing_s(t_s) if spacing_s is None else spacing_s
    if spacing <= 0:
        return BIN_WIDTH_S
    return max(1, round(BIN_WIDTH_S / spacing)) * spacing


def bin_means(
    t_s: np.ndarray, width_s: float, *series: np.ndarray, spacing_s: float | None = None
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Mean time and mean of each series in consecutive bins of ``width_s``; empty bins
    (gaps in the recording) are left out. ``t_s`` must be sorted. Bin edges sit half a
    sample (``spacing_s``, measured when not given) before a sample time, so that rounding
    never moves a sample across an edge."""
    if t_s.size == 0:
        return t_s, [s[:0] for s in series]
    spacing = sample_spacing_s(t_s) if spacing_s is None else spacing_s
    first = t_s[0] - 0.5 * min(spacing, width_s)
    edges = first + width_s * np.arange(int((t_s[-1] - first) / width_s) + 1)
    per_bin = round(width_s / spacing) if spacing > 0 else 0
    if _every_nth_starts(t_s, edges, per_bin):
        # Regular sampling (the usual case): whole bins are the rows of a view, summed in one
        # matrix-vector product with ones (BLAS sums the rows faster than einsum's loop, and
        # far faster than reduceat's one pass per bin); the last bin may be short.
        whole = edges.size - 1
        counts = np.append(np.full(whole, per_bin), t_s.size - whole * per_bin)
        ones = np.ones(per_bin)

        def total(values: np.ndarray) -> np.ndarray:
            sums = np.empty(edges.size)
            rows = values[: whole * per_bin].reshape(whole, per_bin)
            np.matmul(rows, ones, out=sums[:whole])
            sums[whole] = np.sum(values[whole * per_bin :])
            return sums
    else:
        starts = np.searchsorted(t_s, edges)
        starts = starts[np.append(True, np.diff(starts) > 0)]  # one start per occupied bin
        counts = np.diff(np.append(starts, t_s.size))

        def total(values: np.ndarray) -> np.ndarray:
            return np.add.reduceat(values, starts)

    return total(t_s) / counts, [total(s) / counts for s in series]


def _every_nth_starts(t_s: np.ndarray, edges: np.ndarray, per_bin: int) -> bool:
    """Whether every ``per_bin``-th sample is the first at or after each edge (what
    ``np.searchsorted(t_s, edges)`` would find): two gathers check it, where a binary
    search per edge costs several times more on a long recording."""
    guess = per_bin * np.arange(edges.size)
    return bool(
        per_bin > 0
        and guess[-1] < t_s.size
        and np.all(t_s[guess] >= edges)
        and np.all(t_s[guess[1:] - 1] < edges[1:])
    )
