"""Pointwise constitutive laws: linearisation, frame indifference, Biot coupling."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from simulator.constitutive import FiniteStrain, SmallStrain

MU, LAM = 9.4e3, 18.5e3
small_gradients = arrays(np.float64, (3, 3), elements=st.floats(-0.2, 0.2))


def _field(H: np.ndarray) -> np.ndarray:
    """One tensor as a (3, 3, 1, 1) field."""
    return H.reshape(3, 3, 1, 1)


def test_finite_strain_linearises_to_small_strain_at_rest():
    rest = _field(np.zeros((3, 3)))
    finite, small = FiniteStrain.kinematics(rest), SmallStrain.kinematics(rest)
    np.testing.assert_allclose(
        FiniteStrain.stress_tangent(finite, MU, LAM), SmallStrain.stress_tangent(small, MU, LAM)
    )
    np.testing.assert_allclose(FiniteStrain.cofactor(finite), SmallStrain.cofactor(small))
    np.testing.assert_allclose(FiniteStrain.mobility(finite), SmallStrain.mobility(small))


@settings(max_examples=50)
@given(small_gradients, st.floats(0.0, 2 * np.pi))
def test_neo_hookean_stress_is_frame_indifferent(H, angle):
    rotation = np.eye(3)
    c, s = np.cos(angle), np.sin(angle)
    rotation[:2, :2] = [[c, -s], [s, c]]
    F = np.eye(3) + H
    rotated = rotation @ F - np.eye(3)
    P = FiniteStrain.stress(FiniteStrain.kinematics(_field(H)), MU, LAM)[..., 0, 0]
    P_rotated = FiniteStrain.stress(FiniteStrain.kinematics(_field(rotated)), MU, LAM)[..., 0, 0]
    np.testing.assert_allclose(P_rotated, rotation @ P, atol=1e-9 * MU)


@settings(max_examples=50)
@given(small_gradients)
def test_cofactor_is_the_derivative_of_the_volume(H):
    """∂J/∂F = J F⁻ᵀ, by central differences."""
    h = 1e-7
    derivative = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            step = np.zeros((3, 3))
            step[i, j] = h
            plus = FiniteStrain.volume(FiniteStrain.kinematics(_field(H + step)))
            minus = FiniteStrain.volume(FiniteStrain.kinematics(_field(H - step)))
            derivative[i, j] = (plus - minus).item() / (2 * h)
    cofactor = FiniteStrain.cofactor(FiniteStrain.kinematics(_field(H)))[..., 0, 0]
    np.testing.assert_allclose(derivative, cofactor, atol=1e-6)
