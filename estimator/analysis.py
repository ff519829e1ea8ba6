"""From a recording and a geometry to μ and k: per cycle, then the headline result.

Each hold is detected (cycles.py), split into undrained drop and drained creep
(split.py), and turned into χ and μ by the tube model (tube.py) and, where it
creeps, into k by the squeeze model (squeeze.py). The headline μ comes from
the lowest-pressure valid cycle; k from the lowest-pressure cycle that shows
creep, or is "not determinable" with the reason (METHOD.md sections 3–5).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from estimator.cycles import DEFAULT_PRESSURES_MMHG, Hold, detect_holds
from estimator.errors import AnalysisError, GeometryError
from estimator.geometry import Geometry
from estimator.recording import Recording
from estimator.split import HoldSplit, split_holds
from estimator.squeeze import permeability_eq22, radial_velocity
from estimator.tube import axial_stretch, loaded_radius, shear_modulus_eq20, shear_modulus_eq21
from estimator.uncertainty import permeability_interval, shear_modulus_intervals
from estimator.units import M_PER_MM, PA_PER_KPA
from estimator.version import __version__

GAUGE_MISMATCH = 0.10  # recorded vs tape circumference, relative


@dataclass(frozen=True)
class AnalysisParams:
    """Model constants and protocol: M with its calibration range, η, the uncertainty of
    R_0, and the protocol pressures (used only without a pressure channel)."""

    m: float = 0.3
    m_range: tuple[float, float] = (0.16, 0.45)
    viscosity_pa_s: float = 1.0e-3
    r0_uncertainty_mm: float = 3.0
    pressures_mmhg: tuple[float, ...] = DEFAULT_PRESSURES_MMHG

    def __post_init__(self) -> None:
        low, high = self.m_range
        if not (0 < low <= self.m <= high and math.isfinite(high)):
            raise AnalysisError(
                f"M = {self.m:g} must be positive and inside its range {low:g}–{high:g}"
            )
        if not (self.viscosity_pa_s > 0 and math.isfinite(self.viscosity_pa_s)):
            raise AnalysisError(f"the viscosity must be positive, got {self.viscosity_pa_s!r}")
        if not (self.r0_uncertainty_mm >= 0 and math.isfinite(self.r0_uncertainty_mm)):
            raise AnalysisError(
                f"the R_0 uncertainty must be zero or positive, got {self.r0_uncertainty_mm!r}"
            )
        if not self.pressures_mmhg or not all(
            p > 0 and math.isfinite(p) for p in self.pressures_mmhg
        ):
            raise AnalysisError(
                f"the protocol pressures must be positive numbers, got {self.pressures_mmhg!r}"
            )


@dataclass(frozen=True)
class CycleResult:
    """One analysed hold: its split, the tube-model μ (eq. 21, eq. 20) and, when it creeps,
    k (eq. 22)."""

    hold: Hold
    split: HoldSplit
    loaded_radius_m: float
    chi: float
    mu_pa: float
    mu_eq20_pa: float
    mu_ci95_pa: tuple[float, float]
    velocity_m_per_s: float
    k_m2: float | None

    def to_json(self) -> dict:
        h, s = self.hold, self.split
        return {
            "index": h.index,
            "pressure_mmhg": h.pressure_mmhg,
            "t_inflate_s": h.t_inflate_s,
            "t_plateau_s": h.t_plateau_s,
            "t_release_s": h.t_release_s,
            "t_end_s": h.t_end_s,
            "truncated": h.truncated,
            "delta_c_undrained_mm": s.delta_c_undrained_m / M_PER_MM,
            "delta_c_undrained_se_mm": s.delta_c_undrained_se_m / M_PER_MM,
            "delta_c_drained_mm": s.delta_c_drained_m / M_PER_MM,
            "slope_mm_per_min": s.slope_m_per_s / M_PER_MM * 60,
            "slope_se_mm_per_min": s.slope_se_m_per_s / M_PER_MM * 60,
            "creep_z": _finite(s.creep_z),
            "creep_detected": s.creep_detected,
            "noise_mm": s.noise_m / M_PER_MM,
            "fit_start_s": s.fit_start_s,
            "fit_end_s": s.fit_end_s,
            "r_e_mm": self.loaded_radius_m / M_PER_MM,
            "chi": self.chi,
            "mu_kpa": self.mu_pa / PA_PER_KPA,
            "mu_kpa_eq20": self.mu_eq20_pa / PA_PER_KPA,
            "mu_kpa_ci95": [v / PA_PER_KPA for v in self.mu_ci95_pa],
            "v_m_per_s": self.velocity_m_per_s,
            "k_m2": self.k_m2,
            "flags": list(s.flags),
        }


@dataclass(frozen=True)
class Estimate:
    """The headline: μ with its 95 % interval and cycle; k likewise, or the reason why not."""

    mu_pa: float
    mu_eq20_pa: float
    mu_ci95_pa: tuple[float, float]
    mu_cycle: int
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_cycle: int | None
    k_reason: str | None

    @property
    def k_status(self) -> str:
        return "determined" if self.k_m2 is not None else "not_determinable"

    def to_json(self) -> dict:
        return {
            "mu_kpa": self.mu_pa / PA_PER_KPA,
            "mu_kpa_eq20": self.mu_eq20_pa / PA_PER_KPA,
            "mu_kpa_ci95": [v / PA_PER_KPA for v in self.mu_ci95_pa],
            "mu_cycle": self.mu_cycle,
            "k_m2": self.k_m2,
            "k_m2_ci95": list(self.k_ci95_m2) if self.k_ci95_m2 else None,
            "k_cycle": self.k_cycle,
            "k_status": self.k_status,
            "k_reason": self.k_reason,
        }


@dataclass(frozen=True)
class AnalysisResult:
    """Everything ``analyze`` found; ``holds`` and ``splits`` list the analysed cycles."""

    recording: dict
    geometry: Geometry
    params: AnalysisParams
    cycles: list[CycleResult]
    result: Estimate
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def holds(self) -> list[Hold]:
        return [c.hold for c in self.cycles]

    @property
    def splits(self) -> list[HoldSplit]:
        return [c.split for c in self.cycles]

    def to_json(self) -> dict:
        g = self.geometry
        return {
            "estimator_version": __version__,
            "recording": self.recording,
            "geometry": {
                "re_mm": g.outer_radius_m / M_PER_MM,
                "r0_mm": g.core_radius_m / M_PER_MM,
                "b_mm": g.drainage_length_m / M_PER_MM,
                "chamber_width_mm": g.chamber_width_m / M_PER_MM,
                "loaded_half_length_mm": g.loaded_half_length_m / M_PER_MM,
                "test": g.test,
            },
            "params": {
                "m": self.params.m,
                "m_range": list(self.params.m_range),
                "viscosity_pa_s": self.params.viscosity_pa_s,
                "r0_uncertainty_mm": self.params.r0_uncertainty_mm,
            },
            "cycles": [c.to_json() for c in self.cycles],
            "result": self.result.to_json(),
            "warnings": list(self.warnings),
        }


def analyze(
    recording: Recording,
    geometry: Geometry,
    params: AnalysisParams = AnalysisParams(),
    *,
    progress: Callable[[float], None] | None = None,
) -> AnalysisResult:
    """μ and k from ``recording``; AnalysisError when no cycle can be analysed, GeometryError
    when a drop exceeds the tissue layer."""
    report = progress or (lambda fraction: None)
    report(0.0)
    holds = detect_holds(recording, pressures_mmhg=params.pressures_mmhg)
    report(0.3)
    warnings = list(recording.warnings)
    if recording.pressure_pa is None and len(holds) < len(params.pressures_mmhg):
        warnings.append(
            f"{len(holds)} holds found but the protocol lists {len(params.pressures_mmhg)} "
            f"pressures: the first {len(holds)} were used"
        )
    splits = split_holds(recording.t_s, recording.circumference_m, holds, bins=recording.binned)
    report(0.9)
    analysed = []
    for hold, split in zip(holds, splits, strict=True):
        if isinstance(split, AnalysisError):
            warnings.append(f"{split}; the cycle is left out")
            continue
        if split.delta_c_undrained_m <= 0:
            warnings.append(
                f"cycle {hold.index + 1} ({hold.pressure_mmhg:.0f} mmHg): the circumference "
                f"does not drop under load (ΔC_u = {split.delta_c_undrained_m / M_PER_MM:.2f} "
                "mm); the cycle is left out"
            )
            continue
        analysed.append((hold, split))
    cycles = _cycle_results(analysed, geometry, params)
    if not cycles:
        raise AnalysisError(
            "no cycle could be analysed: " + "; ".join(warnings[len(recording.warnings) :])
        )
    warnings += _gauge_mismatch(recording, geometry, cycles[0].split)
    result = AnalysisResult(
        recording=recording.summary(),
        geometry=geometry,
        params=params,
        cycles=cycles,
        result=_select(cycles, geometry, params),
        warnings=tuple(warnings),
    )
    report(1.0)
    return result


def _cycle_results(
    analysed: list[tuple[Hold, HoldSplit]], geometry: Geometry, params: AnalysisParams
) -> list[CycleResult]:
    """The result of each analysed (hold, split); GeometryError at the first drop larger
    than the tissue layer. The μ intervals of all cycles are computed together (a few
    array operations for all, where each cycle alone costs as many)."""
    for hold, split in analysed:
        _check_drop(hold, split, geometry)
    if not analysed:
        return []
    low, high = shear_modulus_intervals(
        np.array([hold.pressure_pa for hold, _ in analysed]),
        geometry,
        np.array([split.delta_c_undrained_m for _, split in analysed]),
        np.array([split.delta_c_undrained_se_m for _, split in analysed]),
        params.r0_uncertainty_mm * M_PER_MM,
    )
    return [
        _cycle_result(hold, split, geometry, params, interval)
        for (hold, split), interval in zip(
            analysed, zip(low.tolist(), high.tolist(), strict=True), strict=True
        )
    ]


def _check_drop(hold: Hold, split: HoldSplit, geometry: Geometry) -> None:
    """GeometryError when the undrained drop is larger than the tissue layer."""
    drop_radius = split.delta_c_undrained_m / (2 * math.pi)
    if drop_radius >= geometry.layer_thickness_m:
        raise GeometryError(
            f"cycle {hold.index + 1} ({hold.pressure_mmhg:.0f} mmHg): the undrained drop of "
            f"{split.delta_c_undrained_m / M_PER_MM:.1f} mm in circumference "
            f"({drop_radius / M_PER_MM:.1f} mm in radius) is larger than the tissue layer "
            f"R_e − R_0 = {geometry.layer_thickness_m / M_PER_MM:.1f} mm; check R_0 (or the "
            "thickness) and the circumference"
        )


def split_shear_modulus(split: HoldSplit, pressure_pa: float, geometry: Geometry) -> float:
    """μ by eq. 21 from one hold's undrained drop (also applied by the simulator's
    calibration to simulated curves)."""
    r_e = loaded_radius(geometry.outer_radius_m, split.delta_c_undrained_m)
    return float(
        shear_modulus_eq21(pressure_pa, geometry.outer_radius_m, geometry.core_radius_m, r_e)
    )


def split_permeability(
    split: HoldSplit, pressure_pa: float, geometry: Geometry, m: float, viscosity_pa_s: float
) -> float:
    """k by eq. 22 from one hold's creep slope with the constant M, whether or not the creep
    is significant (the caller decides whether it may be reported)."""
    return float(
        permeability_eq22(
            radial_velocity(split.slope_m_per_s),
            pressure_pa,
            loaded_radius(geometry.outer_radius_m, split.delta_c_undrained_m),
            geometry.core_radius_m,
            geometry.loaded_half_length_m,
            geometry.drainage_length_m,
            m,
            viscosity_pa_s,
        )
    )


def _cycle_result(
    hold: Hold,
    split: HoldSplit,
    geometry: Geometry,
    params: AnalysisParams,
    mu_ci95_pa: tuple[float, float],
) -> CycleResult:
    """μ by eq. 21 and eq. 20, χ by eq. 5, v and (when it creeps) k by eq. 22; the μ
    interval is given (``_cycle_results``)."""
    R_e, r0 = geometry.outer_radius_m, geometry.core_radius_m
    r_e = float(loaded_radius(R_e, split.delta_c_undrained_m))
    k = None
    if split.creep_detected:
        k = split_permeability(split, hold.pressure_pa, geometry, params.m, params.viscosity_pa_s)
    return CycleResult(
        hold=hold,
        split=split,
        loaded_radius_m=r_e,
        chi=float(axial_stretch(R_e, r0, r_e)),
        mu_pa=split_shear_modulus(split, hold.pressure_pa, geometry),
        mu_eq20_pa=float(shear_modulus_eq20(hold.pressure_pa, R_e, r0, r_e)),
        mu_ci95_pa=mu_ci95_pa,
        velocity_m_per_s=float(radial_velocity(split.slope_m_per_s)),
        k_m2=k,
    )


def _select(cycles: list[CycleResult], geometry: Geometry, params: AnalysisParams) -> Estimate:
    """Lowest-pressure cycle for μ, lowest-pressure creeping cycle for k; complete cycles
    before a truncated one."""

    def order(c: CycleResult) -> tuple:
        return (c.hold.truncated, c.hold.pressure_pa, c.hold.index)

    mu_cycle = min(cycles, key=order)
    creeping = [c for c in cycles if c.k_m2 is not None]
    k_cycle = min(creeping, key=order) if creeping else None
    k_ci = None
    if k_cycle is not None:
        s = k_cycle.split
        k_ci = permeability_interval(
            k_cycle.hold.pressure_pa,
            geometry,
            s.delta_c_undrained_m,
            s.delta_c_undrained_se_m,
            s.slope_m_per_s,
            s.slope_se_m_per_s,
            params.r0_uncertainty_mm * M_PER_MM,
            (params.m_range[0], params.m, params.m_range[1]),
            params.viscosity_pa_s,
        )
    return Estimate(
        mu_pa=mu_cycle.mu_pa,
        mu_eq20_pa=mu_cycle.mu_eq20_pa,
        mu_ci95_pa=mu_cycle.mu_ci95_pa,
        mu_cycle=mu_cycle.hold.index,
        k_m2=k_cycle.k_m2 if k_cycle else None,
        k_ci95_m2=k_ci,
        k_cycle=k_cycle.hold.index if k_cycle else None,
        k_reason=None if k_cycle else _no_creep_reason(cycles),
    )


def _no_creep_reason(cycles: list[CycleResult]) -> str:
    strongest = max(cycles, key=lambda c: abs(_finite(c.split.creep_z) or 0.0))
    z = _finite(strongest.split.creep_z) or 0.0
    rising = ", and there C rises: not creep" if z > 0 else ""
    return (
        "no hold shows creep distinguishable from noise (largest |slope|/SE = "
        f"{abs(z):.1f} at {strongest.hold.pressure_mmhg:.0f} mmHg{rising})"
    )


def _gauge_mismatch(recording: Recording, geometry: Geometry, first: HoldSplit) -> list[str]:
    """A warning when an absolute recording disagrees with the tape circumference."""
    if not recording.circumference_is_absolute:
        return []
    tape = 2 * math.pi * geometry.outer_radius_m
    if abs(first.baseline_m - tape) <= GAUGE_MISMATCH * tape:
        return []
    return [
        f"the recorded circumference before the first inflation ({first.baseline_m / M_PER_MM:.1f}"
        f" mm) differs from the given C_0 = {tape / M_PER_MM:.1f} mm by more than "
        f"{GAUGE_MISMATCH:.0%}: check the circumference or the recording's units"
    ]


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
