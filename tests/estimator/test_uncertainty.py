"""95 % intervals: coverage over seeded noisy repeats, widening with noise, determinism."""

from __future__ import annotations

import dataclasses

import pytest

from estimator.analysis import AnalysisParams, analyze
from estimator.synthetic import DemoParameters, synthesize
from estimator.uncertainty import permeability_interval

# Noise only: the synthetic truth has exact R_0 and M, so their bounds would make any
# interval cover it.
NOISE_ONLY = AnalysisParams(r0_uncertainty_mm=0.0, m_range=(0.3, 0.3))
NOISY = DemoParameters(sampling_hz=10.0, spikes=0, drift_mm_per_min=0.0, noise_mm=0.03)
REPEATS = 40


def _k_interval(cycle, params, analysis):
    s = cycle.split
    return permeability_interval(
        cycle.hold.pressure_pa,
        params.geometry,
        s.delta_c_undrained_m,
        s.delta_c_undrained_se_m,
        s.slope_m_per_s,
        s.slope_se_m_per_s,
        analysis.r0_uncertainty_mm * 1e-3,
        (analysis.m_range[0], analysis.m, analysis.m_range[1]),
        analysis.viscosity_pa_s,
    )


def test_intervals_cover_the_truth_at_about_the_nominal_rate():
    mu_hits = k_hits = total = 0
    for seed in range(REPEATS):
        params = dataclasses.replace(NOISY, seed=seed)
        result = analyze(synthesize(params), params.geometry, NOISE_ONLY)
        for cycle in result.cycles:
            low, high = cycle.mu_ci95_pa
            mu_hits += low <= params.shear_modulus_kpa * 1e3 <= high
            low, high = _k_interval(cycle, params, NOISE_ONLY)
            k_hits += low <= params.permeability_m2 <= high
            total += 1
    # 95 % nominal; the tolerance allows for 120 draws and an estimated noise model.
    assert 0.85 <= mu_hits / total <= 1.0
    assert 0.85 <= k_hits / total <= 1.0


def test_intervals_widen_with_noise():
    quiet = dataclasses.replace(NOISY, noise_mm=0.01, wander_mm=0.005)
    loud = dataclasses.replace(NOISY, noise_mm=0.08, wander_mm=0.04)
    widths = []
    for params in (quiet, loud):
        estimate = analyze(synthesize(params), params.geometry, NOISE_ONLY).result
        widths.append(
            (
                estimate.mu_ci95_pa[1] - estimate.mu_ci95_pa[0],
                estimate.k_ci95_m2[1] - estimate.k_ci95_m2[0],
            )
        )
    assert widths[1][0] > 2 * widths[0][0]
    assert widths[1][1] > 2 * widths[0][1]


def test_core_radius_uncertainty_and_m_range_widen_the_intervals():
    recording = synthesize(NOISY)
    narrow = analyze(recording, NOISY.geometry, NOISE_ONLY).result
    wide = analyze(recording, NOISY.geometry, AnalysisParams()).result
    assert wide.mu_ci95_pa[0] < narrow.mu_ci95_pa[0] < narrow.mu_ci95_pa[1] < wide.mu_ci95_pa[1]
    assert wide.k_ci95_m2[0] < narrow.k_ci95_m2[0] < narrow.k_ci95_m2[1] < wide.k_ci95_m2[1]
    # M from 0.16 to 0.45 around 0.3 alone spans a factor 0.45/0.16 in k.
    assert wide.k_ci95_m2[1] / wide.k_ci95_m2[0] > 0.45 / 0.16


def test_intervals_are_deterministic():
    recording = synthesize(NOISY)
    first = analyze(recording, NOISY.geometry).result
    second = analyze(recording, NOISY.geometry).result
    assert first.mu_ci95_pa == second.mu_ci95_pa
    assert first.k_ci95_m2 == second.k_ci95_m2


def test_intervals_contain_their_estimate():
    estimate = analyze(synthesize(NOISY), NOISY.geometry).result
    assert estimate.mu_ci95_pa[0] < estimate.mu_pa < estimate.mu_ci95_pa[1]
    assert estimate.k_ci95_m2[0] < estimate.k_m2 < estimate.k_ci95_m2[1]
    assert estimate.mu_pa == pytest.approx(9400, rel=0.03)
