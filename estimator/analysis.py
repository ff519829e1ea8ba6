"""From a recording and a geometry to μ and k: per cycle, then the headline result.

Each hold is detected (cycles.py). What the gauge added on its own is found and
taken out: the steps in the quiet stretches (steps.py) and the drift of the
unloaded parts (drift.py). Each hold is split into undrained drop and drained
creep (split.py) and turned into χ and μ by the tube model (tube.py) and, where
it creeps, into k by the squeeze model (squeeze.py). A hold that the recording
does not hold whole (it starts loaded, is cut by a gap, or is never released)
gives no number. The headline μ comes from the lowest-pressure complete cycle
within the physiological range; k from the lowest-pressure cycle that shows
creep the drift cannot explain, or is "not determinable" with the reason and an
upper bound (METHOD.md sections 3–5).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from estimator.contract import (
    CycleRecord,
    DriftRecord,
    EstimateRecord,
    ExcludedRecord,
    FindingRecord,
    GeometryRecord,
    ParamsRecord,
    PartRecord,
    RecordingRecord,
    ResultRecord,
    StepRecord,
)
from estimator.cycles import DEFAULT_PRESSURES_MMHG, Hold, detect_holds
from estimator.drift import SCALE_S, DriftFit, fit_drift
from estimator.errors import AnalysisError, GeometryError
from estimator.flags import Flag, cycle_name, minutes_seconds
from estimator.geometry import Geometry
from estimator.recording import Recording
from estimator.segments import longest_gaps_s, quiet_spans
from estimator.split import (
    BASELINE_MARGIN_S,
    BASELINE_S,
    DRIFT_LIMIT_M_PER_S,
    MM_PER_MIN,
    Z95,
    Correction,
    HoldSplit,
    SplitSet,
    split_test,
)
from estimator.squeeze import permeability_eq22, radial_velocity
from estimator.steps import cumulative_steps, describe, detect_steps
from estimator.tube import axial_stretch, loaded_radius, shear_modulus_eq20, shear_modulus_eq21
from estimator.uncertainty import (
    IntervalPart,
    combined,
    one_sided_quantile,
    permeability_parts,
    shear_modulus_parts,
)
from estimator.units import M_PER_MM, PA_PER_KPA
from estimator.version import __version__

GAUGE_MISMATCH = 0.10  # recorded vs tape circumference, relative
PAPER_M = 0.3
PAPER_M_RANGE = (0.16, 0.45)  # the source paper's finite-element calibration of M
MU_RANGE_PA = (0.5e3, 200e3)  # physiological range: outside it, no headline
K_RANGE_M2 = (1e-17, 1e-9)
GAP_LIMIT_S = 1.0  # a longer gap inside a hold cuts it
RELEASE_SEEN_S = 5.0  # the deflation ramp must be in the recording
DRIFT_DOMINANCE = 0.75  # drift over the hold ≥ this share of the creep: a 13 % error in its
# shape would move k by 10 %: the two cannot be told apart
NEAR_LIMIT_Z = 6.0  # ΔC_d / SE below this (for a well-known SE): near the detection limit


@dataclass(frozen=True)
class AnalysisParams:
    """Model constants and protocol: M with its range, η, the uncertainty of R_0, and the
    protocol pressures (used only without a pressure channel).

    ``m_range`` is the range of M that the k interval spans (``m_bounds``). The default,
    the paper's calibration range 0.16–0.45, goes with the paper's M = 0.3 only: with
    another M a user's M is taken as stated, unless a range of its own is given too.
    None: no range, M exact."""

    m: float = PAPER_M
    m_range: tuple[float, float] | None = PAPER_M_RANGE
    viscosity_pa_s: float = 1.0e-3
    r0_uncertainty_mm: float = 3.0
    pressures_mmhg: tuple[float, ...] = DEFAULT_PRESSURES_MMHG

    def __post_init__(self) -> None:
        if not (self.m > 0 and math.isfinite(self.m)):
            raise AnalysisError(f"M = {self.m:g} must be positive")
        if self.m_bounds is not None:
            low, high = self.m_bounds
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

    @property
    def m_bounds(self) -> tuple[float, float] | None:
        """The range of M the k interval spans (see the class docstring)."""
        if self.m_range == PAPER_M_RANGE and self.m != PAPER_M:
            return None
        return self.m_range


@dataclass(frozen=True)
class CycleResult:
    """One analysed hold: its split, the tube-model μ (eq. 21, eq. 20) and, when it creeps,
    k (eq. 22); the 95 % intervals of μ (total, and measurement noise alone) and the
    cycle's findings (the split's and the analysis')."""

    hold: Hold
    split: HoldSplit
    loaded_radius_m: float
    chi: float
    mu_pa: float
    mu_eq20_pa: float
    mu_ci95_pa: tuple[float, float]
    velocity_m_per_s: float
    k_m2: float | None
    mu_ci95_noise_pa: tuple[float, float] = (math.nan, math.nan)
    findings: tuple[Flag, ...] = ()
    mu_parts: tuple[IntervalPart, ...] = ()

    @property
    def flags(self) -> tuple[str, ...]:
        return tuple(f.message for f in self.findings)

    def to_json(self) -> dict[str, Any]:
        """The cycle's part of the JSON contract (levels as corrected: ``AnalysisResult``
        gives them as recorded)."""
        return _cycle_record(self, None).to_json()


@dataclass(frozen=True)
class ExcludedHold:
    """A hold the recording does not hold whole, or that cannot be split: no μ, no k."""

    hold: Hold
    flag: Flag


@dataclass(frozen=True)
class Estimate:
    """The headline: μ with its 95 % intervals and cycle; k likewise, or the reason why not
    (``k_reason_code`` a flag code) with the largest k the data allow."""

    mu_pa: float
    mu_eq20_pa: float
    mu_ci95_pa: tuple[float, float]
    mu_cycle: int
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_cycle: int | None
    k_reason: str | None
    mu_ci95_noise_pa: tuple[float, float] = (math.nan, math.nan)
    k_ci95_noise_m2: tuple[float, float] | None = None
    k_upper95_m2: float | None = None
    k_reason_code: str | None = None
    mu_parts: tuple[IntervalPart, ...] = ()
    k_parts: tuple[IntervalPart, ...] = ()
    findings: tuple[Flag, ...] = ()

    @property
    def k_status(self) -> str:
        return "determined" if self.k_m2 is not None else "not_determinable"

    def to_json(self) -> dict[str, Any]:
        """The ``result`` object of the JSON contract."""
        return _estimate_record(self).to_json()


@dataclass(frozen=True)
class DriftSummary:
    """The drift taken out: its model, rate (at the middle of the test) and curvature with
    their standard errors, and what it rests on."""

    fit: DriftFit
    rate_m_per_s: float
    rate_se_m_per_s: float
    curvature_m_per_s2: float | None
    curvature_se_m_per_s2: float | None
    p_value: float | None


@dataclass(frozen=True)
class FoundStep:
    """A step found and taken out: where, how large (and its SE), in which stretch."""

    time_s: float
    size_m: float
    size_se_m: float
    kind: str
    cycle: int | None


@dataclass(frozen=True)
class AnalysisResult:
    """Everything ``analyze`` found; ``holds`` and ``splits`` list the analysed cycles."""

    recording: dict[str, Any]
    geometry: Geometry
    params: AnalysisParams
    cycles: list[CycleResult]
    result: Estimate
    warnings: tuple[str, ...] = field(default_factory=tuple)
    excluded: tuple[ExcludedHold, ...] = ()
    findings: tuple[Flag, ...] = ()
    drift: DriftSummary | None = None
    steps: tuple[FoundStep, ...] = ()
    correction: Correction | None = None  # what was taken out (to give levels as recorded)

    @property
    def holds(self) -> list[Hold]:
        return [c.hold for c in self.cycles]

    @property
    def splits(self) -> list[HoldSplit]:
        return [c.split for c in self.cycles]

    def record(self) -> ResultRecord:
        """The result as its JSON contract's typed record (contract.py)."""
        return _record(self)

    def to_json(self) -> dict[str, Any]:
        return self.record().to_json()

    @staticmethod
    def from_json(data: dict[str, Any]) -> ResultRecord:
        """A stored result (of this or an earlier estimator version) as its typed record."""
        return ResultRecord.from_json(data)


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
    findings = [Flag("recording_repair", w) for w in recording.warnings]
    if recording.pressure_pa is None and len(holds) < len(params.pressures_mmhg):
        findings.append(
            Flag(
                "protocol_mismatch",
                f"{len(holds)} holds found but the protocol lists {len(params.pressures_mmhg)} "
                f"pressures: the first {len(holds)} were used",
            )
        )
    bins = recording.binned
    spans = quiet_spans(bins.t_s, holds)
    steps = detect_steps(bins.t_s, bins.circumference_m, spans, bins.width_s)
    drift = fit_drift(bins.t_s, bins.circumference_m - cumulative_steps(steps, bins.t_s), spans)
    correction = Correction(tuple(steps), drift)
    split_set = split_test(
        recording.t_s, recording.circumference_m, holds, bins=bins, correction=correction
    )
    report(0.9)
    # From each hold's baseline window to just past its release (a release lost in a gap
    # is none).
    gaps = longest_gaps_s(
        bins.t_s,
        np.array([h.t_inflate_s - BASELINE_S - BASELINE_MARGIN_S for h in holds]),
        np.array([h.t_release_s + RELEASE_SEEN_S for h in holds]),
    ).tolist()
    excluded = [_incomplete(hold, gap) for hold, gap in zip(holds, gaps, strict=True)]
    analysed: list[tuple[Hold, HoldSplit]] = []
    left_out: list[ExcludedHold] = []
    for hold, split, cut in zip(holds, split_set.splits, excluded, strict=True):
        if cut is not None:
            left_out.append(ExcludedHold(hold, cut))
        elif isinstance(split, AnalysisError):
            left_out.append(
                ExcludedHold(
                    hold, Flag("not_split", f"{split}; the cycle is left out", cycle=hold.index)
                )
            )
        elif split.delta_c_undrained_own_m <= 0:
            name = cycle_name(hold.index, hold.pressure_mmhg)
            left_out.append(
                ExcludedHold(
                    hold,
                    Flag(
                        "no_drop",
                        f"{name}: the circumference does not drop under load (ΔC_u = "
                        f"{split.delta_c_undrained_own_m / M_PER_MM:.2f} mm); the cycle is "
                        "left out",
                        cycle=hold.index,
                    ),
                )
            )
        else:
            analysed.append((hold, split))
    findings += [e.flag for e in left_out]
    if not analysed:
        raise AnalysisError(
            "no cycle could be analysed: " + "; ".join(e.flag.message for e in left_out)
        )
    findings += _test_flags(recording, holds, split_set, correction, analysed)
    cycles = [_cycle_result(hold, split, geometry, params) for hold, split in analysed]
    findings += _gauge_mismatch(recording, geometry, cycles[0].split)
    estimate, cycles = _select(cycles, geometry, params)
    result = AnalysisResult(
        recording=recording.summary(),
        geometry=geometry,
        params=params,
        cycles=cycles,
        result=estimate,
        warnings=tuple(f.message for f in findings if f.code != "drift"),
        excluded=tuple(left_out),
        findings=tuple(findings),
        drift=_drift_summary(drift, split_set),
        steps=tuple(
            FoundStep(s.time_s, s.size_m, math.sqrt(max(v, 0.0)), s.kind, s.cycle)
            for s, v in zip(steps, split_set.step_variances.tolist(), strict=True)
        ),
        correction=correction,
    )
    report(1.0)
    return result


def _incomplete(hold: Hold, gap_s: float) -> Flag | None:
    """Why the recording does not hold ``hold`` whole, if it does not: it starts loaded, is
    never released, or a gap cuts it (``gap_s``, the longest in its span)."""
    name, i = cycle_name(hold.index, hold.pressure_mmhg), hold.index
    if hold.starts_loaded:
        return Flag(
            "starts_loaded",
            f"{name}: the recording starts during this hold, so there is no unloaded baseline "
            "before it; it gives no μ or k",
            cycle=i,
            time_s=hold.t_release_s,
        )
    if hold.truncated:
        return Flag(
            "truncated",
            f"{name}: the recording ends {hold.hold_s:.0f} s into the hold, before its "
            "release; it gives no μ or k",
            cycle=i,
            time_s=hold.t_release_s,
        )
    if gap_s > GAP_LIMIT_S:
        return Flag(
            "gap",
            f"{name}: a {gap_s:.0f}-s gap in the recording cuts this hold; it gives no μ or k",
            cycle=i,
            value=gap_s,
        )
    return None


def _test_flags(
    recording: Recording,
    holds: Sequence[Hold],
    split_set: SplitSet,
    correction: Correction,
    analysed: Sequence[tuple[Hold, HoldSplit]],
) -> list[Flag]:
    """The findings about the whole test: the drift, steps outside the holds, and whether
    the drops could be measured from the start of the test."""
    flags: list[Flag] = []
    drift, uncertainty = correction.drift, split_set.drift
    if drift.order == 0:
        flags.append(
            Flag(
                "drift_unknown",
                "the recording has no unloaded part long enough (lead-in, pauses, tail) to "
                "estimate the gauge's drift; none was taken out",
            )
        )
    else:
        middle = drift.t_ref_s
        rate = drift.rate_m_per_s(middle)
        se = uncertainty.rate_se_m_per_s(drift, middle)
        shape = "a quadratic" if drift.order == 2 else "a straight line"
        flags.append(
            Flag(
                "drift",
                f"the gauge drifts at {rate * MM_PER_MIN:+.3f} ± {se * MM_PER_MIN:.3f} mm/min "
                f"(from {len(drift.parts)} unloaded parts, {drift.unloaded_s:.0f} s, as "
                f"{shape}); the drift was taken out before the split",
                rate_mm_per_min=rate * MM_PER_MIN,
                value=se * MM_PER_MIN,
            )
        )
        fastest = max(
            (abs(drift.rate_m_per_s(h.t_plateau_s)) for h, _ in analysed), default=abs(rate)
        )
        if fastest > DRIFT_LIMIT_M_PER_S:
            flags.append(
                Flag(
                    "drift_large",
                    f"the gauge drifts fast ({fastest * MM_PER_MIN:.2f} mm/min, more than "
                    "0.5 mm/min): check that it is fixed firmly and at a steady temperature",
                    rate_mm_per_min=fastest * MM_PER_MIN,
                )
            )
        if drift.rejected_s:
            times = ", ".join(minutes_seconds(t) for t in drift.rejected_s)
            flags.append(
                Flag(
                    "drift_inconsistent",
                    f"{len(drift.rejected_s)} unloaded part(s) (around {times}) change faster "
                    "than the lead-in (the limb still recovering after a release, or "
                    "movement): the drift was estimated without them",
                    value=float(len(drift.rejected_s)),
                )
            )
        if uncertainty.inconsistent:
            flags.append(
                Flag(
                    "drift_inconsistent",
                    "the circumference changes differently in the unloaded parts than one "
                    "smooth drift explains (incomplete recovery after a hold, or movement); "
                    "the drift's uncertainty was widened accordingly",
                    value=uncertainty.p_value,
                )
            )
    for step in correction.steps:
        if step.kind == "unloaded":
            where = (
                "before the first hold"
                if step.cycle is None
                else f"after {cycle_name(step.cycle, _pressure(holds, step.cycle))}"
            )
            flags.append(
                Flag(
                    "step",
                    f"the circumference steps {describe(step)} at "
                    f"{minutes_seconds(step.time_s)}, {where} (a gauge slip or a movement); "
                    "the step was taken out",
                    cycle=step.cycle,
                    time_s=step.time_s,
                    size_mm=step.size_m * 1e3,
                )
            )
    if any(s.reference_m is None for _, s in analysed) and len(analysed) > 1:
        flags.append(
            Flag(
                "no_initial_baseline",
                "the recording has no baseline before its first hold: each cycle's "
                "undrained drop is measured from its own baseline, so later cycles leave out "
                "the residual deformation of earlier ones and their μ reads high",
            )
        )
    return flags


def _pressure(holds: Sequence[Hold], index: int) -> float:
    return next(h.pressure_mmhg for h in holds if h.index == index)


def _drift_summary(drift: DriftFit, split_set: SplitSet) -> DriftSummary | None:
    if drift.order == 0:
        return None
    u = split_set.drift
    curvature = curvature_se = None
    if drift.order == 2:
        curvature = 2 * float(drift.coefficients[1]) / SCALE_S**2
        curvature_se = 2 * math.sqrt(max(float(u.covariance[1, 1]), 0.0)) / SCALE_S**2
    return DriftSummary(
        fit=drift,
        rate_m_per_s=drift.rate_m_per_s(drift.t_ref_s),
        rate_se_m_per_s=u.rate_se_m_per_s(drift, drift.t_ref_s),
        curvature_m_per_s2=curvature,
        curvature_se_m_per_s2=curvature_se,
        p_value=u.p_value if u.dof > 0 else None,
    )


def split_shear_modulus(split: HoldSplit, pressure_pa: float, geometry: Geometry) -> float:
    """μ by eq. 21 from one hold's undrained drop (also applied by the simulator's
    calibration to simulated curves)."""
    r_e = loaded_radius(geometry.outer_radius_m, split.delta_c_undrained_m)
    return float(
        shear_modulus_eq21(pressure_pa, geometry.outer_radius_m, geometry.core_radius_m, r_e)
    )


def split_velocity(split: HoldSplit) -> float:
    """v = −ΔC_d / (2π Δt) (METHOD.md section 4): the drained change accumulated over the
    hold over its duration, the paper's definition, wherever M is used or calibrated."""
    return float(radial_velocity(split.drained_slope_m_per_s))


def split_permeability(
    split: HoldSplit, pressure_pa: float, geometry: Geometry, m: float, viscosity_pa_s: float
) -> float:
    """k by eq. 22 from one hold's drained change with the constant M, whether or not the
    creep is significant (the caller decides whether it may be reported)."""
    return float(
        permeability_eq22(
            split_velocity(split),
            pressure_pa,
            loaded_radius(geometry.outer_radius_m, split.delta_c_undrained_m),
            geometry.core_radius_m,
            geometry.loaded_half_length_m,
            geometry.drainage_length_m,
            m,
            viscosity_pa_s,
        )
    )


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


def _cycle_result(
    hold: Hold, split: HoldSplit, geometry: Geometry, params: AnalysisParams
) -> CycleResult:
    """μ by eq. 21 and eq. 20, χ by eq. 5, v and (when it creeps) k by eq. 22, μ's
    intervals; GeometryError for a drop larger than the tissue layer."""
    _check_drop(hold, split, geometry)
    R_e, r0 = geometry.outer_radius_m, geometry.core_radius_m
    r_e = float(loaded_radius(R_e, split.delta_c_undrained_m))
    mu = split_shear_modulus(split, hold.pressure_pa, geometry)
    parts = shear_modulus_parts(
        hold.pressure_pa,
        geometry,
        split.delta_c_undrained_m,
        split.delta_c_undrained_se_m,
        split.quantile,
        params.r0_uncertainty_mm * M_PER_MM,
        split.undrained_shape_m,
    )
    findings = list(split.findings)
    name = cycle_name(hold.index, hold.pressure_mmhg)
    k = None
    if split.creep_detected:
        k = split_permeability(split, hold.pressure_pa, geometry, params.m, params.viscosity_pa_s)
        if abs(split.drift_over_hold_m) >= DRIFT_DOMINANCE * split.delta_c_drained_m:
            findings.append(
                Flag(
                    "drift_dominates",
                    f"{name}: the gauge drift during the hold "
                    f"({split.drift_over_hold_m * 1e3:+.2f} mm) is comparable to the creep "
                    f"({split.delta_c_drained_m * 1e3:.2f} mm): they cannot be told apart, "
                    "so this hold gives no k",
                    cycle=hold.index,
                    size_mm=split.drift_over_hold_m * 1e3,
                )
            )
            k = None
    if not MU_RANGE_PA[0] <= mu <= MU_RANGE_PA[1]:
        findings.append(
            Flag(
                "mu_out_of_range",
                f"{name}: μ = {mu / PA_PER_KPA:.3g} kPa lies outside the physiological range "
                f"{MU_RANGE_PA[0] / PA_PER_KPA:g}–{MU_RANGE_PA[1] / PA_PER_KPA:g} kPa; check "
                "the geometry and the recording",
                cycle=hold.index,
                value=mu / PA_PER_KPA,
            )
        )
    if k is not None and not K_RANGE_M2[0] <= k <= K_RANGE_M2[1]:
        findings.append(
            Flag(
                "k_out_of_range",
                f"{name}: k = {k:.2e} m² lies outside the physiological range "
                f"{K_RANGE_M2[0]:.0e}–{K_RANGE_M2[1]:.0e} m²",
                cycle=hold.index,
                value=k,
            )
        )
    return CycleResult(
        hold=hold,
        split=split,
        loaded_radius_m=r_e,
        chi=float(axial_stretch(R_e, r0, r_e)),
        mu_pa=mu,
        mu_eq20_pa=float(shear_modulus_eq20(hold.pressure_pa, R_e, r0, r_e)),
        mu_ci95_pa=combined(mu, parts, floor=0.0),
        velocity_m_per_s=split_velocity(split),
        k_m2=k,
        mu_ci95_noise_pa=(parts[0].low, parts[0].high),
        findings=tuple(findings),
        mu_parts=tuple(parts),
    )


def _has(cycle: CycleResult, code: str) -> bool:
    return any(f.code == code for f in cycle.findings)


def _select(
    cycles: list[CycleResult], geometry: Geometry, params: AnalysisParams
) -> tuple[Estimate, list[CycleResult]]:
    """The lowest-pressure complete cycle within range for μ; the lowest-pressure creeping
    cycle within range, with creep the drift cannot explain, for k. The cycles come back
    with the headline's own findings (near the detection limit) added."""

    def order(c: CycleResult) -> tuple[float, int]:
        return (c.hold.pressure_pa, c.hold.index)

    in_range = [c for c in cycles if not _has(c, "mu_out_of_range")]
    if not in_range:
        raise AnalysisError(
            "no cycle gives a shear modulus within the physiological range: "
            + "; ".join(
                f.message for c in cycles for f in c.findings if f.code == "mu_out_of_range"
            )
        )
    mu_cycle = min(in_range, key=order)
    creeping = [c for c in cycles if c.k_m2 is not None and not _has(c, "k_out_of_range")]
    k_cycle = min(creeping, key=order) if creeping else None
    headline: list[Flag] = []
    k_parts: list[IntervalPart] = []
    k_noise = k_total = None
    upper = None
    reason = code = None
    lowest = min(cycles, key=order)
    if k_cycle is not None:
        assert k_cycle.k_m2 is not None
        k_parts = cycle_permeability_parts(k_cycle, geometry, params)
        k_noise = (max(0.0, k_parts[0].low), k_parts[0].high)
        k_total = combined(k_cycle.k_m2, k_parts, floor=0.0)
        s = k_cycle.split
        if s.drained_z < NEAR_LIMIT_Z * s.quantile / Z95:
            flag = Flag(
                "near_detection_limit",
                f"{cycle_name(k_cycle.hold.index, k_cycle.hold.pressure_mmhg)}: the creep "
                f"that k rests on is only {s.drained_z:.1f} standard errors above the noise; "
                "near the detection limit, k is more likely to read high than low",
                cycle=k_cycle.hold.index,
                value=s.drained_z,
            )
            headline.append(flag)
            cycles = [
                _with_flag(c, flag) if c.hold.index == k_cycle.hold.index else c for c in cycles
            ]
    else:
        reason, code = _no_k_reason(cycles)
        upper = _k_upper(lowest, geometry, params)
    estimate = Estimate(
        mu_pa=mu_cycle.mu_pa,
        mu_eq20_pa=mu_cycle.mu_eq20_pa,
        mu_ci95_pa=mu_cycle.mu_ci95_pa,
        mu_cycle=mu_cycle.hold.index,
        k_m2=k_cycle.k_m2 if k_cycle else None,
        k_ci95_m2=k_total,
        k_cycle=k_cycle.hold.index if k_cycle else None,
        k_reason=reason,
        mu_ci95_noise_pa=mu_cycle.mu_ci95_noise_pa,
        k_ci95_noise_m2=k_noise,
        k_upper95_m2=upper,
        k_reason_code=code,
        mu_parts=mu_cycle.mu_parts,
        k_parts=tuple(k_parts),
        findings=tuple(headline),
    )
    return estimate, cycles


def _with_flag(cycle: CycleResult, flag: Flag) -> CycleResult:
    return replace(cycle, findings=(*cycle.findings, flag))


def cycle_permeability_parts(
    cycle: CycleResult,
    geometry: Geometry,
    params: AnalysisParams,
    *,
    drained_rate_m_per_s: float | None = None,
) -> list[IntervalPart]:
    """The parts of the k interval of one cycle (whether or not it gives the headline); at
    another creep rate of the circumference, without its noise, when one is given."""
    s = cycle.split
    rate, rate_se = s.drained_slope_m_per_s, s.drained_slope_se_m_per_s
    if drained_rate_m_per_s is not None:
        rate, rate_se = drained_rate_m_per_s, 0.0
    return permeability_parts(
        cycle.hold.pressure_pa,
        geometry,
        s.delta_c_undrained_m,
        s.delta_c_undrained_se_m,
        rate,
        rate_se,
        s.quantile,
        params.r0_uncertainty_mm * M_PER_MM,
        s.drained_shape_m / s.drained_s,
        params.m,
        params.m_bounds,
        params.viscosity_pa_s,
    )


def _k_upper(cycle: CycleResult, geometry: Geometry, params: AnalysisParams) -> float:
    """The largest k the lowest-pressure cycle's creep allows: its drained change at the
    one-sided 95 % bound of the noise, widened by the upper parts of R₀, M and the drift
    shape (in quadrature, relative)."""
    s = cycle.split
    bound = max(s.delta_c_drained_m + one_sided_quantile(s.noise_dof) * s.delta_c_drained_se_m, 0.0)
    parts = cycle_permeability_parts(
        cycle, geometry, params, drained_rate_m_per_s=-bound / s.drained_s
    )
    k = parts[0].high  # the noise part is a point here (its SE was set to zero)
    if k <= 0:
        return 0.0
    return combined(k, parts[1:])[1]


def _no_k_reason(cycles: Sequence[CycleResult]) -> tuple[str, str]:
    """Why no cycle gives k, and the flag code that says it."""
    dominated = [c for c in cycles if _has(c, "drift_dominates")]
    if dominated:
        c = dominated[0]
        return (
            "the gauge drift is comparable to the creep "
            f"({cycle_name(c.hold.index, c.hold.pressure_mmhg)}: drift "
            f"{c.split.drift_over_hold_m * 1e3:+.2f} mm, creep "
            f"{c.split.delta_c_drained_m * 1e3:.2f} mm over the hold): they cannot be "
            "separated",
            "drift_dominates",
        )
    outside = [c for c in cycles if _has(c, "k_out_of_range")]
    if outside:
        return (
            "the creep gives k outside the physiological range "
            f"({K_RANGE_M2[0]:.0e}–{K_RANGE_M2[1]:.0e} m²)",
            "k_out_of_range",
        )
    strongest = max(cycles, key=lambda c: abs(_finite(c.split.drained_z) or 0.0))
    z = _finite(strongest.split.drained_z) or 0.0
    rising = ", and there C rises: not creep" if z < 0 else ""
    return (
        "no hold shows creep distinguishable from noise (largest ΔC_d/SE = "
        f"{abs(z):.1f} at {strongest.hold.pressure_mmhg:.0f} mmHg{rising})",
        "no_creep",
    )


def _gauge_mismatch(recording: Recording, geometry: Geometry, first: HoldSplit) -> list[Flag]:
    """A warning when an absolute recording disagrees with the tape circumference."""
    if not recording.circumference_is_absolute:
        return []
    tape = 2 * math.pi * geometry.outer_radius_m
    if abs(first.baseline_m - tape) <= GAUGE_MISMATCH * tape:
        return []
    return [
        Flag(
            "gauge_mismatch",
            "the recorded circumference before the first inflation "
            f"({first.baseline_m / M_PER_MM:.1f} mm) differs from the given C_0 = "
            f"{tape / M_PER_MM:.1f} mm by more than {GAUGE_MISMATCH:.0%}: check the "
            "circumference or the recording's units",
        )
    ]


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


# The JSON contract (contract.py): the records of a result.


def _mm(value_m: float | None) -> float | None:
    return None if value_m is None or not math.isfinite(value_m) else value_m / M_PER_MM


def _kpa(pair: tuple[float, float]) -> list[float]:
    return [v / PA_PER_KPA for v in pair]


def _finding(flag: Flag) -> FindingRecord:
    return FindingRecord(
        code=flag.code,
        severity=flag.severity,
        message=flag.message,
        cycle=flag.cycle,
        time_s=flag.time_s,
        size_mm=flag.size_mm,
        rate_mm_per_min=flag.rate_mm_per_min,
        value=flag.value,
    )


def _parts(parts: Sequence[IntervalPart], scale: float) -> list[PartRecord]:
    return [PartRecord(p.part, p.label, p.low / scale, p.high / scale) for p in parts]


def _cycle_record(c: CycleResult, correction: Correction | None) -> CycleRecord:
    h, s = c.hold, c.split

    def recorded(level_m: float | None, t_s: float) -> float | None:
        """A level of the corrected curve as the recording has it (drift and steps kept)."""
        if level_m is None or correction is None:
            return _mm(level_m)
        return _mm(level_m + float(correction(np.array([t_s]))[0]))

    rate = s.drained_slope_m_per_s / M_PER_MM * 60
    return CycleRecord(
        index=h.index,
        pressure_mmhg=h.pressure_mmhg,
        t_inflate_s=h.t_inflate_s,
        t_plateau_s=h.t_plateau_s,
        t_release_s=h.t_release_s,
        t_end_s=h.t_end_s,
        truncated=h.truncated,
        delta_c_undrained_mm=s.delta_c_undrained_m / M_PER_MM,
        delta_c_drained_mm=s.delta_c_drained_m / M_PER_MM,
        slope_mm_per_min=s.slope_m_per_s / M_PER_MM * 60,
        creep_detected=s.creep_detected,
        chi=c.chi,
        mu_kpa=c.mu_pa / PA_PER_KPA,
        mu_kpa_eq20=c.mu_eq20_pa / PA_PER_KPA,
        mu_kpa_ci95=_kpa(c.mu_ci95_pa),
        v_m_per_s=c.velocity_m_per_s,
        k_m2=c.k_m2,
        flags=list(c.flags),
        delta_c_undrained_se_mm=s.delta_c_undrained_se_m / M_PER_MM,
        slope_se_mm_per_min=s.slope_se_m_per_s / M_PER_MM * 60,
        creep_z=_finite(s.creep_z),
        noise_mm=s.noise_m / M_PER_MM,
        fit_start_s=s.fit_start_s,
        fit_end_s=s.fit_end_s,
        r_e_mm=c.loaded_radius_m / M_PER_MM,
        measured_from="own_baseline" if s.reference_m is None else "start",
        delta_c_undrained_own_mm=_mm(s.delta_c_undrained_own_m),
        delta_c_undrained_own_se_mm=_mm(s.delta_c_undrained_own_se_m),
        delta_c_drained_se_mm=_mm(s.delta_c_drained_se_m),
        drained_s=_finite(s.drained_s),
        drained_rate_mm_per_min=_finite(rate),
        drained_rate_se_mm_per_min=_finite(s.drained_slope_se_m_per_s / M_PER_MM * 60),
        drained_z=_finite(s.drained_z),
        curvature=_finite(s.curvature),
        curvature_z=_finite(s.curvature_z),
        drift_mm=_mm(s.drift_over_hold_m),
        baseline_mm=recorded(s.baseline_m, h.t_inflate_s - BASELINE_MARGIN_S - BASELINE_S / 2),
        intercept_mm=recorded(s.intercept_m, h.t_plateau_s),
        release_level_mm=recorded(s.release_level_m, h.t_plateau_s + s.drained_s),
        reference_mm=recorded(s.reference_m, h.t_inflate_s) if s.reference_m is not None else None,
        noise_dof=_finite(s.noise_dof),
        mu_kpa_ci95_noise=_kpa(c.mu_ci95_noise_pa),
        mu_kpa_ci95_parts=_parts(c.mu_parts, PA_PER_KPA),
        findings=[_finding(f) for f in c.findings],
    )


def _record(r: AnalysisResult) -> ResultRecord:
    g, p, e = r.geometry, r.params, r.result
    drift = None
    if r.drift is not None:
        d = r.drift
        per_min2 = 60.0**2 / M_PER_MM
        drift = DriftRecord(
            model="quadratic" if d.fit.order == 2 else "linear",
            rate_mm_per_min=d.rate_m_per_s * MM_PER_MIN,
            rate_se_mm_per_min=d.rate_se_m_per_s * MM_PER_MIN,
            curvature_mm_per_min2=None
            if d.curvature_m_per_s2 is None
            else d.curvature_m_per_s2 * per_min2,
            curvature_se_mm_per_min2=None
            if d.curvature_se_m_per_s2 is None
            else d.curvature_se_m_per_s2 * per_min2,
            parts=len(d.fit.parts),
            unloaded_s=d.fit.unloaded_s,
            p_value=d.p_value,
        )
    m_bounds = p.m_bounds
    return ResultRecord(
        estimator_version=__version__,
        recording=RecordingRecord(
            samples=int(r.recording["samples"]),
            duration_s=float(r.recording["duration_s"]),
            sampling_hz=float(r.recording["sampling_hz"]),
            warnings=list(r.recording["warnings"]),
        ),
        geometry=GeometryRecord(
            re_mm=g.outer_radius_m / M_PER_MM,
            r0_mm=g.core_radius_m / M_PER_MM,
            b_mm=g.drainage_length_m / M_PER_MM,
            chamber_width_mm=g.chamber_width_m / M_PER_MM,
            loaded_half_length_mm=g.loaded_half_length_m / M_PER_MM,
            test=g.test,
        ),
        params=ParamsRecord(
            m=p.m,
            m_range=None if m_bounds is None else list(m_bounds),
            viscosity_pa_s=p.viscosity_pa_s,
            r0_uncertainty_mm=p.r0_uncertainty_mm,
            pressures_mmhg=list(p.pressures_mmhg),
        ),
        result=_estimate_record(e),
        cycles=[_cycle_record(c, r.correction) for c in r.cycles],
        warnings=list(r.warnings),
        excluded_holds=[
            ExcludedRecord(
                index=x.hold.index,
                pressure_mmhg=x.hold.pressure_mmhg,
                t_inflate_s=x.hold.t_inflate_s,
                t_release_s=x.hold.t_release_s,
                code=x.flag.code,
                reason=x.flag.message,
            )
            for x in r.excluded
        ],
        drift=drift,
        steps=[
            StepRecord(
                time_s=s.time_s,
                size_mm=s.size_m / M_PER_MM,
                size_se_mm=s.size_se_m / M_PER_MM,
                where=s.kind,
                cycle=s.cycle,
            )
            for s in r.steps
        ],
        findings=[_finding(f) for f in r.findings],
    )


def _estimate_record(e: Estimate) -> EstimateRecord:
    return EstimateRecord(
        mu_kpa=e.mu_pa / PA_PER_KPA,
        mu_kpa_eq20=e.mu_eq20_pa / PA_PER_KPA,
        mu_kpa_ci95=_kpa(e.mu_ci95_pa),
        mu_cycle=e.mu_cycle,
        k_m2=e.k_m2,
        k_m2_ci95=None if e.k_ci95_m2 is None else list(e.k_ci95_m2),
        k_cycle=e.k_cycle,
        k_status=e.k_status,
        k_reason=e.k_reason,
        mu_kpa_ci95_noise=_kpa(e.mu_ci95_noise_pa),
        k_m2_ci95_noise=None if e.k_ci95_noise_m2 is None else list(e.k_ci95_noise_m2),
        k_m2_upper95=e.k_upper95_m2,
        k_reason_code=e.k_reason_code,
        mu_kpa_ci95_parts=_parts(e.mu_parts, PA_PER_KPA),
        k_m2_ci95_parts=_parts(e.k_parts, 1.0),
        findings=[_finding(f) for f in e.findings],
    )
