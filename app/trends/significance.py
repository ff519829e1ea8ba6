"""Is a change since baseline larger than the measurements can resolve? And how to say it.

Two measurements each carry a 95 % interval. Their difference is taken as
real only when it exceeds the two half-widths combined in quadrature (the
half-width of the difference of two independent estimates). μ's interval is
symmetric enough to use in kPa; k's interval is asymmetric (it is symmetric
on log k), so k is compared as ln k and its change is reported in per cent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from app.web.numbers import format_number


class Direction(StrEnum):
    UP = "up"
    DOWN = "down"
    FLAT = "flat"  # within the combined uncertainty
    UNKNOWN = "unknown"  # an interval is missing: the change cannot be judged


ARROWS = {Direction.UP: "↑", Direction.DOWN: "↓", Direction.FLAT: "→", Direction.UNKNOWN: "?"}

Interval = tuple[float, float] | None


@dataclass(frozen=True)
class Change:
    """A change from baseline to latest, on the scale it is judged on."""

    delta: float  # μ: kPa; k: ln(k / k_baseline)
    uncertainty: float | None  # combined 95 % half-width on the same scale; None if unknown
    direction: Direction

    @property
    def arrow(self) -> str:
        return ARROWS[self.direction]

    @property
    def percent(self) -> float:
        """For a change on the log scale: the relative change in per cent."""
        return 100.0 * math.expm1(self.delta)


def half_width(low: float, high: float) -> float:
    return (high - low) / 2.0


def combined(first: float, second: float) -> float:
    """The half-width of a difference of two independent estimates (quadrature sum)."""
    return math.hypot(first, second)


def judge(delta: float, uncertainty: float | None) -> Direction:
    if uncertainty is None or not math.isfinite(uncertainty):
        return Direction.UNKNOWN
    if abs(delta) <= uncertainty:
        return Direction.FLAT
    return Direction.UP if delta > 0 else Direction.DOWN


def _valid_interval(interval: Interval, *, positive: bool) -> bool:
    if interval is None:
        return False
    low, high = interval
    if not (math.isfinite(low) and math.isfinite(high)) or high < low:
        return False
    return low > 0 if positive else True


def mu_change(
    baseline_kpa: float, baseline_ci: Interval, latest_kpa: float, latest_ci: Interval
) -> Change:
    """μ's change in kPa, judged against the combined 95 % half-widths."""
    delta = latest_kpa - baseline_kpa
    uncertainty = None
    if (
        baseline_ci is not None
        and latest_ci is not None
        and _valid_interval(baseline_ci, positive=False)
        and _valid_interval(latest_ci, positive=False)
    ):
        uncertainty = combined(half_width(*baseline_ci), half_width(*latest_ci))
    return Change(delta=delta, uncertainty=uncertainty, direction=judge(delta, uncertainty))


def k_change(
    baseline_m2: float, baseline_ci: Interval, latest_m2: float, latest_ci: Interval
) -> Change:
    """k's change as ln(k / k_baseline), judged against the combined half-widths of ln k."""
    if baseline_m2 <= 0 or latest_m2 <= 0:
        raise ValueError("permeability must be positive to compare on a log scale")
    delta = math.log(latest_m2) - math.log(baseline_m2)
    uncertainty = None
    if (
        baseline_ci is not None
        and latest_ci is not None
        and _valid_interval(baseline_ci, positive=True)
        and _valid_interval(latest_ci, positive=True)
    ):
        log_widths = [
            half_width(math.log(low), math.log(high)) for low, high in (baseline_ci, latest_ci)
        ]
        uncertainty = combined(*log_widths)
    return Change(delta=delta, uncertainty=uncertainty, direction=judge(delta, uncertainty))


def _size(value: float) -> str:
    """A change's size as people read it: 0.1 below 10, whole numbers above."""
    return f"{abs(value):.1f}" if abs(value) < 10 else f"{abs(value):.0f}"


def _signed(value: float) -> str:
    text = _size(value)
    if float(text) == 0:
        return text
    return ("+" if value > 0 else "−") + text


VERDICT = {
    Direction.UP: "beyond the measurement uncertainty",
    Direction.DOWN: "beyond the measurement uncertainty",
    Direction.FLAT: "within the measurement uncertainty",
    Direction.UNKNOWN: "but its measurement uncertainty is not known, so it cannot be judged",
}


# Neutral words: a change is higher or lower than the baseline, never better or worse.
def describe_mu(change: Change) -> str:
    """E.g. "μ 4.1 kPa higher than baseline, beyond the measurement uncertainty (±1.2 kPa)"."""
    size = _size(change.delta)
    if change.direction is Direction.UP:
        head = f"μ {size} kPa higher than baseline"
    elif change.direction is Direction.DOWN:
        head = f"μ {size} kPa lower than baseline"
    else:
        head = f"μ {_signed(change.delta)} kPa from baseline"
    return f"{head}, {VERDICT[change.direction]}{_plusminus(change.uncertainty, ' kPa')}."


def describe_k(change: Change) -> str:
    """E.g. "k −12 % from baseline, within the measurement uncertainty"."""
    percent = change.percent
    if change.direction is Direction.UP:
        head = f"k {_size(percent)} % higher than baseline"
    elif change.direction is Direction.DOWN:
        head = f"k {_size(percent)} % lower than baseline"
    else:
        head = f"k {_signed(percent)} % from baseline"
    return f"{head}, {VERDICT[change.direction]}{_plusminus_factor(change.uncertainty)}."


def _plusminus(uncertainty: float | None, unit: str) -> str:
    return "" if uncertainty is None else f" (±{format_number(uncertainty, 2)}{unit})"


def _plusminus_factor(log_uncertainty: float | None) -> str:
    """The combined log-scale half-width as the factor it allows (e.g. "a factor of 1.4")."""
    if log_uncertainty is None:
        return ""
    return f" (a factor of {format_number(math.exp(log_uncertainty), 2)} either way)"


def ratio_interval(
    numerator: float, numerator_ci: Interval, denominator: float, denominator_ci: Interval
) -> Interval:
    """The 95 % interval of numerator ÷ denominator from the two intervals, combined in
    quadrature on the log scale (the half-widths of ln numerator and ln denominator, as
    for k's change): symmetric on log, as a ratio's uncertainty is. None where either value
    or interval is missing or not positive."""
    if numerator <= 0 or denominator <= 0 or numerator_ci is None or denominator_ci is None:
        return None
    if not (
        _valid_interval(numerator_ci, positive=True)
        and _valid_interval(denominator_ci, positive=True)
    ):
        return None
    width = combined(
        half_width(math.log(numerator_ci[0]), math.log(numerator_ci[1])),
        half_width(math.log(denominator_ci[0]), math.log(denominator_ci[1])),
    )
    ratio = numerator / denominator
    return (ratio * math.exp(-width), ratio * math.exp(width))
