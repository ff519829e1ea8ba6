"""Geometry input and validation (METHOD.md section 2)."""

from __future__ import annotations

import math

import pytest

from estimator.errors import GeometryError
from estimator.geometry import Geometry


def test_circumference_gives_the_outer_radius():
    g = Geometry.from_inputs(circumference_mm=565.5, r0_mm=60)
    assert g.outer_radius_m == pytest.approx(0.5655 / (2 * math.pi))
    assert g.core_radius_m == pytest.approx(0.060)


def test_thickness_gives_the_core_radius():
    g = Geometry.from_inputs(re_mm=90, thickness_mm=25)
    assert g.core_radius_m == pytest.approx(0.065)
    assert g.layer_thickness_m == pytest.approx(0.025)


def test_loaded_half_length_follows_the_test_type():
    two = Geometry.from_inputs(re_mm=90, r0_mm=60, chamber_width_mm=90)
    single = Geometry.from_inputs(re_mm=90, r0_mm=60, chamber_width_mm=90, test="single")
    assert two.loaded_half_length_m == pytest.approx(0.090)
    assert single.loaded_half_length_m == pytest.approx(0.045)
    assert two.drainage_length_m == pytest.approx(0.030)


@pytest.mark.parametrize(
    ("inputs", "message"),
    [
        ({"r0_mm": 60}, "give exactly one of the circumference C_0 or the outer radius R_e"),
        ({"circumference_mm": 565, "re_mm": 90, "r0_mm": 60}, "both were given"),
        ({"re_mm": 90}, "give exactly one of the core radius R_0 or the layer thickness"),
        ({"re_mm": 90, "r0_mm": 60, "thickness_mm": 30}, "both were given"),
        ({"re_mm": 60, "r0_mm": 90}, "R_0 = 90.0 mm must be smaller than the outer radius"),
        ({"re_mm": 60, "r0_mm": 60}, "must be smaller"),
        ({"re_mm": 60, "thickness_mm": 70}, "is not smaller than the outer radius"),
        ({"re_mm": 90, "r0_mm": 60, "b_mm": 0}, "b must be a finite positive number"),
        ({"re_mm": 90, "r0_mm": 60, "chamber_width_mm": -90}, "W must be a finite positive"),
        ({"re_mm": float("nan"), "r0_mm": 60}, "R_e must be a finite positive number"),
        ({"circumference_mm": -5, "r0_mm": 60}, "the circumference C_0 must be"),
        ({"re_mm": 90, "r0_mm": 60, "test": "triple"}, "unknown test type 'triple'"),
    ],
)
def test_impossible_geometry_is_refused_with_a_clear_message(inputs, message):
    with pytest.raises(GeometryError, match=message.replace("(", r"\(")):
        Geometry.from_inputs(**inputs)
