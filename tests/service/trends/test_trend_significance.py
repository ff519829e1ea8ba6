"""Whether a change since baseline exceeds the measurement uncertainty, and how it is said."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from app.trends.significance import (
    Direction,
    combined,
    describe_k,
    describe_mu,
    judge,
    k_change,
    mu_change,
)

mu_values = st.floats(min_value=0.5, max_value=80.0)
half_widths = st.floats(min_value=0.01, max_value=20.0)
k_values = st.floats(min_value=1e-16, max_value=1e-10)
factors = st.floats(min_value=1.01, max_value=10.0)


@given(mu_values, half_widths, mu_values, half_widths)
def test_mu_is_flat_exactly_within_the_quadrature_sum(base, h1, latest, h2) -> None:
    change = mu_change(base, (base - h1, base + h1), latest, (latest - h2, latest + h2))
    assert change.uncertainty == pytest.approx(math.sqrt(h1**2 + h2**2))
    assume(abs(abs(latest - base) - change.uncertainty) > 1e-9)
    if abs(latest - base) < change.uncertainty:
        assert change.direction is Direction.FLAT
    else:
        assert change.direction is (Direction.UP if latest > base else Direction.DOWN)


@given(mu_values, half_widths, mu_values, half_widths)
def test_swapping_baseline_and_latest_reverses_the_direction(base, h1, latest, h2) -> None:
    forward = mu_change(base, (base - h1, base + h1), latest, (latest - h2, latest + h2))
    backward = mu_change(latest, (latest - h2, latest + h2), base, (base - h1, base + h1))
    reverse = {Direction.UP: Direction.DOWN, Direction.DOWN: Direction.UP}
    assert backward.direction is reverse.get(forward.direction, forward.direction)


@given(k_values, factors, k_values, factors, st.floats(min_value=1e-3, max_value=1e3))
def test_k_is_judged_on_log_k_whatever_its_scale(base, f1, latest, f2, scale) -> None:
    """Intervals symmetric on log k: [k/f, k·f]; the half-width on ln k is ln f."""
    change = k_change(base, (base / f1, base * f1), latest, (latest / f2, latest * f2))
    assert change.uncertainty == pytest.approx(math.hypot(math.log(f1), math.log(f2)))
    assert change.delta == pytest.approx(math.log(latest / base))
    scaled = k_change(
        base * scale,
        (base * scale / f1, base * scale * f1),
        latest * scale,
        (latest * scale / f2, latest * scale * f2),
    )
    assert (
        scaled.direction is change.direction or abs(abs(change.delta) - change.uncertainty) < 1e-9
    )


def test_an_asymmetric_k_interval_is_compared_on_the_log_scale() -> None:
    # k doubled; each interval spans a factor of 1.5 either way on log k: ln 2 > √2·ln 1.5.
    doubled = k_change(1e-13, (1e-13 / 1.5, 1.5e-13), 2e-13, (2e-13 / 1.5, 3e-13))
    assert doubled.direction is Direction.UP
    assert doubled.percent == pytest.approx(100.0)
    # The same doubling with intervals of a factor of 2 either way is within the uncertainty.
    wide = k_change(1e-13, (0.5e-13, 2e-13), 2e-13, (1e-13, 4e-13))
    assert wide.direction is Direction.FLAT


@pytest.mark.parametrize(
    ("baseline_ci", "latest_ci"),
    [
        (None, (9.0, 11.0)),
        ((7.0, 9.0), None),
        ((9.0, 7.0), (9.0, 11.0)),
        ((float("nan"), 1.0), None),
    ],
)
def test_a_missing_or_broken_interval_cannot_be_judged(baseline_ci, latest_ci) -> None:
    change = mu_change(8.0, baseline_ci, 10.0, latest_ci)
    assert change.direction is Direction.UNKNOWN
    assert "cannot be judged" in describe_mu(change)


def test_k_must_be_positive_to_compare() -> None:
    with pytest.raises(ValueError, match="positive"):
        k_change(0.0, None, 1e-13, None)
    assert k_change(1e-13, (0.0, 2e-13), 2e-13, (1e-13, 3e-13)).direction is Direction.UNKNOWN


def test_the_words_say_the_size_the_direction_and_the_verdict() -> None:
    rose = mu_change(8.0, (7.5, 8.5), 12.1, (11.5, 12.7))
    assert describe_mu(rose) == (
        "μ 4.1 kPa higher than baseline, beyond the measurement uncertainty (±0.78 kPa)."
    )
    fell = mu_change(12.0, (11.0, 13.0), 8.0, (7.0, 9.0))
    assert describe_mu(fell).startswith("μ 4.0 kPa lower than baseline, beyond")
    within = k_change(1e-13, (0.5e-13, 2e-13), 0.88e-13, (0.44e-13, 1.76e-13))
    assert describe_k(within) == (
        "k −12 % from baseline, within the measurement uncertainty (a factor of 2.7 either way)."
    )
    assert describe_mu(mu_change(8.0, (7.0, 9.0), 8.0, (7.0, 9.0))).startswith(
        "μ 0.0 kPa from baseline, within"
    )


@given(st.floats(min_value=-100, max_value=100), st.floats(min_value=0, max_value=100))
def test_judge_is_flat_on_the_boundary_and_unknown_without_uncertainty(delta, width) -> None:
    assert judge(delta, None) is Direction.UNKNOWN
    assert judge(delta, abs(delta)) is Direction.FLAT
    assert judge(delta, math.inf) is Direction.UNKNOWN
    assert combined(width, 0.0) == pytest.approx(width)
