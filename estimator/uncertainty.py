"""95 % intervals for μ and k, deterministic by construction (no random draws).

The intervals a result carries are built from their parts (``shear_modulus_parts``,
``permeability_parts``, combined by ``combined``; described below, before them): each
source of uncertainty alone, the measurement noise on its own, and the total.

The older bounds (``shear_modulus_interval(s)``, ``permeability_interval``, kept for the
simulator's calibration) propagate the noise linearly into one σ and evaluate the
estimate and its σ at R_0 − δ, R_0, R_0 + δ (and at M_min, M, M_max for k): the interval
runs from the lowest estimate − 1.96 σ to the highest estimate + 1.96 σ.

R_0 + δ is capped at 90 % of the way from R_0 to the loaded radius r_e: a core reaching
the loaded surface would make every modulus possible.

The noise part rests on estimated standard errors, whose noise model gives back what
the creep line absorbed of the correlated noise (regression.py, ``restore_absorbed``),
with a Student-t quantile on the degrees of freedom that model rests on (split.py,
``_noise_dof``): on the independent generator's recordings with AR(1) wander of 2, 5
and 20 s, a pulse and breathing, the noise-only intervals contained the truth in 95 %
(μ) and 97 % (k) of 210 holds (benchmarks/robustness.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import t as student_t

from estimator.geometry import Geometry
from estimator.squeeze import permeability_eq22, radial_velocity
from estimator.tube import loaded_radius, shear_modulus_eq21

Z95 = 1.959964
CORE_CAP = 0.9


def core_radii(geometry: Geometry, r0_uncertainty_m: float, loaded_radius_m: Any) -> np.ndarray:
    """R_0 − δ, R_0, R_0 + δ, kept inside (0, r_e), along a last axis of three (one row per
    loaded radius when ``loaded_radius_m`` is an array)."""
    r0 = geometry.core_radius_m
    high = r0 + np.minimum(r0_uncertainty_m, CORE_CAP * (np.asarray(loaded_radius_m) - r0))
    low = max(r0 - r0_uncertainty_m, 1e-3 * r0)
    if high.ndim == 0:  # one loaded radius (each cycle's intervals): no broadcasting needed
        return np.array([low, r0, high])
    return np.stack(np.broadcast_arrays(low, r0, high), axis=-1)


def shear_modulus_interval(
    pressure_pa: float,
    geometry: Geometry,
    delta_c_undrained_m: float,
    delta_c_undrained_se_m: float,
    r0_uncertainty_m: float,
) -> tuple[float, float]:
    """95 % interval of μ₂₁ (METHOD.md eq. 21) from the noise in ΔC_u and R_0 ± δ."""
    low, high = shear_modulus_intervals(
        np.array([pressure_pa]),
        geometry,
        np.array([delta_c_undrained_m]),
        np.array([delta_c_undrained_se_m]),
        r0_uncertainty_m,
    )
    return float(low[0]), float(high[0])


def shear_modulus_intervals(
    pressure_pa: np.ndarray,
    geometry: Geometry,
    delta_c_undrained_m: np.ndarray,
    delta_c_undrained_se_m: np.ndarray,
    r0_uncertainty_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``shear_modulus_interval`` of each of several cycles (1-d arrays), all at once: a
    handful of array operations for all cycles, where each cycle alone costs as many."""
    R_e = geometry.outer_radius_m
    r0 = core_radii(geometry, r0_uncertainty_m, loaded_radius(R_e, delta_c_undrained_m))
    step = np.maximum(delta_c_undrained_se_m, 1e-9 * delta_c_undrained_m)
    # Per cycle (first axis): ΔC_u and its central-difference neighbours (second axis) by
    # each R_0 (last axis), in one call.
    dcu = (
        delta_c_undrained_m[:, None, None] + np.array([[0.0], [1.0], [-1.0]]) * step[:, None, None]
    )
    mu = shear_modulus_eq21(
        pressure_pa[:, None, None], R_e, r0[:, None, :], loaded_radius(R_e, dcu)
    )
    centre, up, down = mu[:, 0], mu[:, 1], mu[:, 2]
    slope = (up - down) / (2 * step[:, None])
    sigma = np.abs(slope) * delta_c_undrained_se_m[:, None]
    return np.min(centre - Z95 * sigma, axis=1), np.max(centre + Z95 * sigma, axis=1)


def permeability_interval(
    pressure_pa: float,
    geometry: Geometry,
    delta_c_undrained_m: float,
    delta_c_undrained_se_m: float,
    slope_m_per_s: float,
    slope_se_m_per_s: float,
    r0_uncertainty_m: float,
    m_values: tuple[float, float, float],
    viscosity_pa_s: float,
) -> tuple[float, float]:
    """95 % interval of k (METHOD.md eq. 22) from the noise in slope and ΔC_u, R_0 ± δ and
    the range of M; the lower end is never below zero."""
    R_e = geometry.outer_radius_m
    r0 = core_radii(geometry, r0_uncertainty_m, float(loaded_radius(R_e, delta_c_undrained_m)))
    r0, m = np.meshgrid(r0, np.asarray(m_values, dtype=float))
    step = max(delta_c_undrained_se_m, 1e-9 * delta_c_undrained_m)

    def k(dcu: Any, slope: float) -> Any:
        return permeability_eq22(
            radial_velocity(slope),
            pressure_pa,
            loaded_radius(R_e, dcu),
            r0,
            geometry.loaded_half_length_m,
            geometry.drainage_length_m,
            m,
            viscosity_pa_s,
        )

    # ΔC_u and its central-difference neighbours stacked on a leading axis, in one call.
    dcu = delta_c_undrained_m + np.array([0.0, step, -step])[:, None, None]
    centre, up, down = k(dcu, slope_m_per_s)
    by_dcu = (up - down) / (2 * step)
    by_slope = centre / slope_m_per_s  # k is linear in the slope
    sigma = np.hypot(by_dcu * delta_c_undrained_se_m, by_slope * slope_se_m_per_s)
    return max(0.0, float(np.min(centre - Z95 * sigma))), float(np.max(centre + Z95 * sigma))


# The intervals a clinician reads: each source of uncertainty alone ("parts"), the
# measurement-noise part on its own, and the total.
#
# * noise: the standard errors of the split (the hold's own noise, and that of the drift
#   and the steps taken out, all measured by the same gauge), with the Student-t quantile
#   of the noise model's degrees of freedom;
# * drift: the shape of the drift (the estimate with a drift of the next lower order);
# * R₀: the user's ± on the core radius;
# * M: k ∝ 1/M, so M's range scales k by M/M_max … M/M_min, centred on the M in use.
#
# The parts are independent, so they add in quadrature, on each side of the estimate
# separately (the lower and upper half-widths differ: μ and k are not linear in the drop
# or in M). This replaces taking the extremes of every bound at once, which let the fixed
# bounds (R₀ ± 3 mm, M 0.16–0.45) swamp everything else.


@dataclass(frozen=True)
class IntervalPart:
    """One source of uncertainty and the 95 % interval it alone would give."""

    part: str  # "noise", "drift", "r0" or "m"
    label: str  # what it is, in words a page can show as they are
    low: float
    high: float


def combined(
    estimate: float, parts: Sequence[IntervalPart], *, floor: float | None = None
) -> tuple[float, float]:
    """The total interval: each side's half-widths of ``parts`` added in quadrature; the
    lower end never below ``floor``."""
    below = math.sqrt(sum(max(estimate - p.low, 0.0) ** 2 for p in parts))
    above = math.sqrt(sum(max(p.high - estimate, 0.0) ** 2 for p in parts))
    low = estimate - below
    if floor is not None:
        low = max(low, floor)
    return low, estimate + above


def _ordered(a: float, b: float) -> tuple[float, float]:
    return (a, b) if a <= b else (b, a)


def shear_modulus_parts(
    pressure_pa: float,
    geometry: Geometry,
    delta_c_undrained_m: float,
    delta_c_undrained_se_m: float,
    quantile: float,
    r0_uncertainty_m: float,
    drift_shape_m: float,
) -> list[IntervalPart]:
    """The parts of μ₂₁'s interval (METHOD.md eq. 21): noise, drift shape, R₀; each end
    is eq. 21 at the drop (or core radius) moved to that end, all in one call."""
    R_e, r0 = geometry.outer_radius_m, geometry.core_radius_m
    half = quantile * delta_c_undrained_se_m
    layer = 2 * math.pi * (R_e - r0)
    shape = abs(drift_shape_m)
    largest = min(delta_c_undrained_m + half, 0.999 * layer)
    low_core, _, high_core = core_radii(geometry, r0_uncertainty_m, loaded_radius(R_e, largest))
    drops = np.clip(
        delta_c_undrained_m + np.array([half, -half, -shape, shape, 0.0, 0.0]), 1e-9, 0.999 * layer
    )
    cores = np.array([r0, r0, r0, r0, float(low_core), float(high_core)])
    mu = shear_modulus_eq21(pressure_pa, R_e, cores, loaded_radius(R_e, drops)).tolist()
    parts = [IntervalPart("noise", "measurement noise", *_ordered(mu[0], mu[1]))]
    if shape:
        parts.append(IntervalPart("drift", "shape of the gauge drift", *_ordered(mu[2], mu[3])))
    if r0_uncertainty_m:
        parts.append(
            IntervalPart(
                "r0", f"core radius R₀ ± {r0_uncertainty_m * 1e3:g} mm", *_ordered(mu[4], mu[5])
            )
        )
    return parts


def permeability_parts(
    pressure_pa: float,
    geometry: Geometry,
    delta_c_undrained_m: float,
    delta_c_undrained_se_m: float,
    drained_rate_m_per_s: float,
    drained_rate_se_m_per_s: float,
    quantile: float,
    r0_uncertainty_m: float,
    drift_shape_m_per_s: float,
    m: float,
    m_range: tuple[float, float] | None,
    viscosity_pa_s: float,
) -> list[IntervalPart]:
    """The parts of k's interval (METHOD.md eq. 22) from the creep rate −ΔC_d/Δt of the
    circumference and the drop: noise, drift shape, R₀, M."""
    R_e, r0 = geometry.outer_radius_m, geometry.core_radius_m

    def k(drop: float, rate: float, core: float = r0, constant: float = m) -> float:
        return float(
            permeability_eq22(
                radial_velocity(rate),
                pressure_pa,
                loaded_radius(R_e, drop),
                core,
                geometry.loaded_half_length_m,
                geometry.drainage_length_m,
                constant,
                viscosity_pa_s,
            )
        )

    centre = k(delta_c_undrained_m, drained_rate_m_per_s)
    step = max(delta_c_undrained_se_m, 1e-9 * delta_c_undrained_m)
    by_drop = (
        k(delta_c_undrained_m + step, drained_rate_m_per_s)
        - k(delta_c_undrained_m - step, drained_rate_m_per_s)
    ) / (2 * step)
    by_rate = k(delta_c_undrained_m, -1.0) * -1.0  # k is linear in the rate
    sigma = math.hypot(by_drop * delta_c_undrained_se_m, by_rate * drained_rate_se_m_per_s)
    parts = [
        IntervalPart(
            "noise", "measurement noise", centre - quantile * sigma, centre + quantile * sigma
        )
    ]
    if drift_shape_m_per_s:
        shifted = [
            k(delta_c_undrained_m, drained_rate_m_per_s + s)
            for s in (-abs(drift_shape_m_per_s), abs(drift_shape_m_per_s))
        ]
        parts.append(IntervalPart("drift", "shape of the gauge drift", *_ordered(*shifted)))
    if r0_uncertainty_m:
        low, _, high = core_radii(
            geometry, r0_uncertainty_m, float(loaded_radius(R_e, delta_c_undrained_m))
        )
        parts.append(
            IntervalPart(
                "r0",
                f"core radius R₀ ± {r0_uncertainty_m * 1e3:g} mm",
                *_ordered(
                    k(delta_c_undrained_m, drained_rate_m_per_s, float(low)),
                    k(delta_c_undrained_m, drained_rate_m_per_s, float(high)),
                ),
            )
        )
    if m_range is not None and m_range != (m, m):
        low_m, high_m = m_range
        parts.append(
            IntervalPart(
                "m",
                f"calibration constant M {low_m:g}–{high_m:g}",
                centre * m / high_m,
                centre * m / low_m,
            )
        )
    return parts


def one_sided_quantile(dof: float) -> float:
    """t_{0.95, ν}: the one-sided 95 % quantile (1.645 for a well-known noise model)."""
    return 1.644854 if not math.isfinite(dof) else float(student_t.ppf(0.95, dof))
