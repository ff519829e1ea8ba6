"""The squeeze model (METHOD.md eq. 22)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.squeeze import permeability_eq22, radial_velocity, velocity_eq22


def test_eq22_by_hand_for_the_paper_geometry():
    # r_e = 82.4 mm, r_0 = 60 mm, B = 90 mm, b = 30 mm, P = 100 mmHg, M = 0.3,
    # v = −1 µm/s: k = η r_e |v| B (B + 2b) / (M P (r_e² − r_0²)).
    numerator = 1e-3 * 0.0824 * 1e-6 * 0.090 * 0.150
    denominator = 0.3 * 13332.2 * (0.0824**2 - 0.060**2)
    k = permeability_eq22(-1e-6, 13332.2, 0.0824, 0.060, 0.090, 0.030, 0.3, 1e-3)
    assert k == pytest.approx(numerator / denominator, rel=1e-12)
    assert k == pytest.approx(8.72e-14, rel=1e-2)


def test_inward_creep_gives_positive_permeability_and_outward_negative():
    args = (13332.2, 0.0824, 0.060, 0.090, 0.030, 0.3, 1e-3)
    assert permeability_eq22(-1e-6, *args) > 0
    assert permeability_eq22(1e-6, *args) < 0


def test_radial_velocity_is_the_circumference_slope_over_two_pi():
    assert radial_velocity(-2 * math.pi * 1e-6) == pytest.approx(-1e-6)


@settings(max_examples=40)
@given(
    k=st.floats(1e-16, 1e-11),
    pressure=st.floats(2000.0, 20000.0),
    r0=st.floats(0.02, 0.09),
    layer=st.floats(0.005, 0.04),
    half_length=st.floats(0.03, 0.1),
    b=st.floats(0.005, 0.06),
    m=st.floats(0.16, 0.45),
)
def test_forward_and_inverse_eq22_are_each_others_inverse(
    k, pressure, r0, layer, half_length, b, m
):
    r_e = r0 + layer
    v = velocity_eq22(k, pressure, r_e, r0, half_length, b, m, 1e-3)
    assert v < 0
    back = permeability_eq22(v, pressure, r_e, r0, half_length, b, m, 1e-3)
    assert back == pytest.approx(k, rel=1e-12)
