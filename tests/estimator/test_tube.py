"""The tube model (METHOD.md section 3): reference numbers, eq. 20 against quadrature."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from estimator.tube import (
    axial_stretch,
    loaded_radius,
    loaded_radius_eq21,
    shear_modulus_eq20,
    shear_modulus_eq21,
)
from estimator.units import PA_PER_MMHG

R_E, R_0 = 0.090, 0.060

# METHOD.md section 7: P [mmHg], u_eu [mm], χ, μ₂₁ [kPa], μ₂₀ [kPa].
REFERENCE = [
    (50, 4.1, 1.1909, 10.350, 10.375),
    (80, 6.2, 1.3149, 10.046, 10.077),
    (100, 7.6, 1.4108, 9.586, 9.618),
]


@pytest.mark.parametrize(("p_mmhg", "u_mm", "chi", "mu21_kpa", "mu20_kpa"), REFERENCE)
def test_reference_numbers_of_method_section_7(p_mmhg, u_mm, chi, mu21_kpa, mu20_kpa):
    r_e = R_E - u_mm * 1e-3
    pressure = p_mmhg * PA_PER_MMHG
    assert axial_stretch(R_E, R_0, r_e) == pytest.approx(chi, rel=1e-3)
    assert shear_modulus_eq21(pressure, R_E, R_0, r_e) / 1e3 == pytest.approx(mu21_kpa, rel=1e-3)
    assert shear_modulus_eq20(pressure, R_E, R_0, r_e) / 1e3 == pytest.approx(mu20_kpa, rel=1e-3)


def test_loaded_radius_converts_a_circumference_drop_to_radius():
    assert loaded_radius(R_E, 2 * math.pi * 4.1e-3) == pytest.approx(R_E - 4.1e-3)


def _stretches(chi, r0, r):
    """B_rr and B_zz of the deformed layer at radius r (METHOD.md section 3)."""
    c = (1 - chi) * r0**2
    b_rr = (chi * r**2 + c) / (chi**2 * r**2)
    b_phiphi = r**2 / (chi * r**2 + c)
    return b_rr, b_phiphi, chi**2


def _axial_force_per_mu(pressure_over_mu, outer, r0, r_e):
    """∫ 2π r σ_zz/μ dr over [r_0, r_e], σ from radial equilibrium with σ_rr(r_e) = −P.

    dσ_rr/dr = −(σ_rr − σ_φφ)/r and σ_rr − σ_φφ = μ (B_rr − B_φφ), so
    σ_rr(r) = −P + μ ∫_r^{r_e} (B_rr − B_φφ)/s ds; the hydrostatic pressure follows from
    σ_rr = −p + μ B_rr, hence σ_zz = −p + μ B_zz = σ_rr + μ (B_zz − B_rr)."""
    chi = axial_stretch(outer, r0, r_e)

    def sigma_zz(r):
        b_rr, _, b_zz = _stretches(chi, r0, r)
        inner, _ = quad(
            lambda s: (_stretches(chi, r0, s)[0] - _stretches(chi, r0, s)[1]) / s,
            r,
            r_e,
            epsabs=1e-13,
            epsrel=1e-11,
        )
        return -pressure_over_mu + inner + (b_zz - b_rr)

    force, _ = quad(lambda r: 2 * math.pi * r * sigma_zz(r), r0, r_e, epsabs=1e-15, epsrel=1e-10)
    return force


@settings(max_examples=20)
@given(
    outer_mm=st.floats(50.0, 110.0),
    layer_share=st.floats(0.1, 0.6),
    drop_share=st.floats(0.02, 0.5),
    pressure_mmhg=st.floats(20.0, 150.0),
)
def test_eq20_closed_form_gives_zero_axial_force(outer_mm, layer_share, drop_share, pressure_mmhg):
    outer = outer_mm * 1e-3
    r0 = outer * (1 - layer_share)
    r_e = outer - drop_share * (outer - r0)
    pressure = pressure_mmhg * PA_PER_MMHG
    mu = shear_modulus_eq20(pressure, outer, r0, r_e)
    # The force is linear in 1/μ: it vanishes exactly at the closed-form μ₂₀.
    scale = abs(_axial_force_per_mu(0.0, outer, r0, r_e))
    assert abs(_axial_force_per_mu(pressure / mu, outer, r0, r_e)) <= 1e-7 * scale


@settings(max_examples=30)
@given(
    outer_mm=st.floats(50.0, 110.0),
    layer_mm=st.floats(8.0, 40.0),
    mu_kpa=st.floats(2.0, 60.0),
    pressure_mmhg=st.floats(20.0, 150.0),
)
def test_eq21_inverse_returns_the_radius_that_gives_the_modulus(
    outer_mm, layer_mm, mu_kpa, pressure_mmhg
):
    outer, r0 = outer_mm * 1e-3, (outer_mm - layer_mm) * 1e-3
    pressure = pressure_mmhg * PA_PER_MMHG
    r_e = loaded_radius_eq21(pressure, mu_kpa * 1e3, outer, r0)
    assert r0 < r_e < outer
    assert shear_modulus_eq21(pressure, outer, r0, r_e) == pytest.approx(mu_kpa * 1e3, rel=1e-9)
    # σ_zz(r_e) = 0 is what eq. 21 closes the axial problem with.
    b_rr, _, b_zz = _stretches(axial_stretch(outer, r0, r_e), r0, r_e)
    assert -pressure + mu_kpa * 1e3 * (b_zz - b_rr) == pytest.approx(0.0, abs=1e-6 * pressure)


def test_eq20_and_eq21_agree_within_half_a_percent_on_clinical_data():
    for p_mmhg, u_mm, *_ in REFERENCE:
        r_e = R_E - u_mm * 1e-3
        p = p_mmhg * PA_PER_MMHG
        ratio = shear_modulus_eq20(p, R_E, R_0, r_e) / shear_modulus_eq21(p, R_E, R_0, r_e)
        assert abs(ratio - 1) < 0.005
