"""A headline number's two intervals in words: the measurement noise alone, and the total
with its named parts (noise, drift, R₀, M: whatever the result carries) and the one that
dominates it.

The parts are the estimator's (``EstimateRecord.mu_kpa_ci95_parts``): each the 95 % range
that source alone gives. The widest on a log scale (the values are positive) dominates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from app.analysis.result import Interval, StoredPart

PART_WORDS = {
    "noise": "the measurement noise of the gauge",
    "drift": "the gauge drift taken out",
    "r0": "the uncertainty of the core radius R₀",
    "m": "the squeeze model's constant M",
}


def part_words(part: StoredPart) -> str:
    """A part in words: ours where the code is known, else the estimator's label."""
    return PART_WORDS.get(part.part, part.label or part.part)


def log_width(part: StoredPart) -> float:
    """ln(high / low); infinite when an end is not positive."""
    if part.low > 0 and part.high > 0:
        return math.log(part.high / part.low)
    return math.inf


def dominant_part(parts: list[StoredPart]) -> StoredPart | None:
    """The part with the widest range on a log scale (None without parts)."""
    return max(parts, key=log_width) if parts else None


@dataclass(frozen=True)
class ShownPart:
    words: str
    low: float
    high: float
    dominant: bool


@dataclass(frozen=True)
class ShownIntervals:
    """Both intervals of one number, the parts of the total and what dominates it."""

    noise: Interval | None
    total: Interval | None
    parts: tuple[ShownPart, ...]
    dominant_words: str | None


def shown_intervals(
    noise: Interval | None, total: Interval | None, parts: list[StoredPart]
) -> ShownIntervals:
    top = dominant_part(parts)
    return ShownIntervals(
        noise=noise,
        total=total,
        parts=tuple(ShownPart(part_words(p), p.low, p.high, dominant=p is top) for p in parts),
        dominant_words=(f"The total interval is set mostly by {part_words(top)}." if top else None),
    )
