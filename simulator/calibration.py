"""Patient-specific calibration of the squeeze model's M and of the tube model's μ against
the skin (METHOD.md section 6, patient-specific use (b)).

Eq. 22 needs a constant M that the source paper calibrated only on average
(0.3, range 0.16–0.45), and eq. 21 neglects the skin, so that it overestimates
μ (METHOD.md section 7). Both errors depend on the patient's geometry,
protocol and tissue, which the simulator can reproduce. One fixed point
settles both:

1. simulate the patient's test with the current (μ, k) and the user's skin;
2. apply the estimator's split and eq. 22 to the simulated curve: the M for
   which eq. 22 returns the simulated (known) k is the calibrated M; apply
   eq. 21 likewise: the ratio of its μ to the simulated μ is eq. 21's
   misestimate f for this patient;
3. re-estimate from the measured curve: k = k(M = 0.3) · 0.3 / M (eq. 22 is
   inversely proportional to M), μ = μ₂₁ / f;
4. repeat until k and μ change by less than 2 % (at most 6 iterations). The
   next (μ, k) to simulate with is the re-estimate (the plain step) or, after
   two plain steps on one mesh, the limit their ratio predicts for the plain
   path, which converges slowly where M or f depends strongly on k or μ.

The fixed point need not be unique: on a thin layer under stiff skin, a
stiffer and far more permeable tissue can give the simulated split the same
undrained drop and creep slope (its fast early creep passes for undrained).
Following the plain path from the standard estimate found the right one in
every case of the benchmark (benchmarks/calibration.py); a quasi-Newton
(Broyden) step was seen to land on the other, which is why none is taken.

Only the holds up to the ones μ and k come from are simulated (later holds
cannot change them). The first iteration runs on the coarse mesh, which
changes M and f by about 0.3 % against the default mesh, far inside the 2 %
stopping band; the linear model is not used, as its M is about 25 % off the
finite-deformation one at 50 mmHg.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from estimator.analysis import (
    AnalysisResult,
    CycleResult,
    split_permeability,
    split_shear_modulus,
)
from estimator.recording import Recording
from estimator.uncertainty import permeability_interval
from estimator.units import M_PER_MM, PA_PER_KPA, PA_PER_MMHG
from simulator.errors import SimulatorError
from simulator.materials import Skin
from simulator.replay import DEFAULT_SKIN, detected_protocol, patient_scenario, simulated_cycle
from simulator.simulation import SimulationResult, simulate
from simulator.stepping import SolverLimits
from simulator.version import __version__

TOLERANCE = 0.02
MAX_ITERATIONS = 6
FIRST_MESH = "coarse"
LAMBDA_MAX = 0.8  # extrapolate at most 4 plain steps ahead
# Where no hold creeps, μ is calibrated on a tissue that barely drains within a hold: a
# permeability below the clinical range (5–45e-14 m², METHOD.md section 6).
NO_CREEP_PERMEABILITY_M2 = 1e-15


@dataclass(frozen=True)
class CalibrationStep:
    """One simulation of the fixed point: the (μ, k) simulated, what eq. 21 and eq. 22 make of
    the simulated split (f = μ₂₁ / μ, the M returning k), and the re-estimates they give."""

    iteration: int
    mesh: str
    shear_modulus_pa: float
    permeability_m2: float
    mu_factor: float
    m: float | None
    next_shear_modulus_pa: float
    next_permeability_m2: float | None
    wall_s: float

    def to_json(self) -> dict:
        return {
            "iteration": self.iteration,
            "mesh": self.mesh,
            "simulated_mu_kpa": self.shear_modulus_pa / PA_PER_KPA,
            "simulated_k_m2": self.permeability_m2,
            "mu_factor": self.mu_factor,
            "m": self.m,
            "next_mu_kpa": self.next_shear_modulus_pa / PA_PER_KPA,
            "next_k_m2": self.next_permeability_m2,
            "wall_s": self.wall_s,
        }


@dataclass(frozen=True)
class Calibration:
    """Calibrated μ (skin-corrected) and k (patient-specific M), beside the standard ones.

    ``k_ci95_m2`` is the estimator's interval (noise and R_0 ± δ) at the calibrated M, with
    M's own uncertainty narrowed from the paper's range to the fixed point's 2 % band;
    ``mu_ci95_pa`` is the estimator's interval divided by f. ``k_m2`` is None, with
    ``k_reason``, when the measured curve shows no creep.
    """

    mu_pa: float
    mu_ci95_pa: tuple[float, float]
    mu_factor: float
    mu_cycle: int
    standard_mu_pa: float
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    m: float | None
    k_cycle: int | None
    k_reason: str | None
    standard_k_m2: float | None
    standard_m: float
    skin: Skin | None
    converged: bool
    steps: tuple[CalibrationStep, ...]
    model: str
    mesh: str
    wall_s: float

    def to_json(self) -> dict:
        skin = self.skin
        return {
            "simulator_version": __version__,
            "mu_kpa": self.mu_pa / PA_PER_KPA,
            "mu_kpa_ci95": [v / PA_PER_KPA for v in self.mu_ci95_pa],
            "mu_factor": self.mu_factor,
            "mu_cycle": self.mu_cycle,
            "standard_mu_kpa": self.standard_mu_pa / PA_PER_KPA,
            "k_m2": self.k_m2,
            "k_m2_ci95": list(self.k_ci95_m2) if self.k_ci95_m2 else None,
            "k_status": "determined" if self.k_m2 is not None else "not_determinable",
            "k_reason": self.k_reason,
            "m": self.m,
            "k_cycle": self.k_cycle,
            "standard_k_m2": self.standard_k_m2,
            "standard_m": self.standard_m,
            "skin": None
            if skin is None
            else {
                "youngs_modulus_mpa": skin.youngs_modulus_pa / 1e6,
                "poisson_ratio": skin.poisson_ratio,
                "thickness_mm": skin.thickness_m / M_PER_MM,
            },
            "converged": self.converged,
            "tolerance": TOLERANCE,
            "iterations": [s.to_json() for s in self.steps],
            "model": self.model,
            "mesh": self.mesh,
            "wall_s": self.wall_s,
        }


def _cycle(analysis: AnalysisResult, index: int) -> CycleResult:
    return next(c for c in analysis.cycles if c.hold.index == index)


def _calibrated_interval(
    analysis: AnalysisResult, cycle: CycleResult, m: float
) -> tuple[float, float]:
    """The estimator's k interval with M in [M/(1+tol), M (1+tol)] instead of its range."""
    s, params = cycle.split, analysis.params
    return permeability_interval(
        cycle.hold.pressure_pa,
        analysis.geometry,
        s.delta_c_undrained_m,
        s.delta_c_undrained_se_m,
        s.slope_m_per_s,
        s.slope_se_m_per_s,
        params.r0_uncertainty_mm * M_PER_MM,
        (m / (1.0 + TOLERANCE), m, m * (1.0 + TOLERANCE)),
        params.viscosity_pa_s,
    )


def _changed(new: float, old: float) -> float:
    return abs(new / old - 1.0)


def calibrate(
    analysis: AnalysisResult,
    recording: Recording,
    *,
    skin: Skin | None = DEFAULT_SKIN,
    model: str = "finite",
    mesh: str = "default",
    progress: Callable[[float], None] | None = None,
    limits: SolverLimits | None = None,
) -> Calibration:
    """Calibrate μ against the skin ``skin`` (the user's skin stiffness; default METHOD.md
    section 6's 0.25 MPa) and M, hence k, for the patient of ``analysis`` of ``recording``,
    on the protocol the recording was run with. ``progress`` receives the fraction of the
    at most 6 simulations done; ``limits`` applies to the calibration as a whole.
    SimulationFailedError when a simulation fails, SimulatorError when the simulated curve
    shows no creep to calibrate M on."""
    start = time.perf_counter()
    limits = limits or SolverLimits()
    estimate, params = analysis.result, analysis.params
    mu_cycle = _cycle(analysis, estimate.mu_cycle)
    k_cycle = _cycle(analysis, estimate.k_cycle) if estimate.k_cycle is not None else None
    protocol = detected_protocol(analysis, recording).protocol
    last = max(estimate.mu_cycle, estimate.k_cycle or 0)
    if last >= len(protocol.cycles):
        raise SimulatorError(
            f"{len(protocol.cycles)} holds are detected in the recording but the estimate "
            f"rests on hold {last + 1}: give the recording that was analysed"
        )
    protocol = replace(protocol, cycles=protocol.cycles[: last + 1])
    mu = estimate.mu_pa
    k = estimate.k_m2 if estimate.k_m2 is not None else NO_CREEP_PERMEABILITY_M2
    steps: list[CalibrationStep] = []
    converged = False
    for iteration in range(1, MAX_ITERATIONS + 1):
        step_mesh = FIRST_MESH if iteration == 1 and mesh != FIRST_MESH else mesh
        step_start = time.perf_counter()
        result = simulate(
            patient_scenario(
                analysis,
                protocol,
                shear_modulus_pa=mu,
                permeability_m2=k,
                skin=skin,
                model=model,
                mesh=step_mesh,
            ),
            progress=_share(progress, iteration),
            limits=limits.after(time.perf_counter() - start),
        )
        step = _step(iteration, step_mesh, result, analysis, mu, k, k_cycle, mu_cycle)
        steps.append(replace(step, wall_s=time.perf_counter() - step_start))
        next_k = step.next_permeability_m2
        mu_done = _changed(step.next_shear_modulus_pa, mu) < TOLERANCE
        k_done = next_k is None or _changed(next_k, k) < TOLERANCE
        if mu_done and k_done and step_mesh == mesh:
            converged = True
            break
        mu, next_point_k = next_point(steps)
        k = next_point_k if next_point_k is not None else k
    if progress is not None:
        progress(1.0)
    final = steps[-1]
    return Calibration(
        mu_pa=final.next_shear_modulus_pa,
        mu_ci95_pa=tuple(v / final.mu_factor for v in estimate.mu_ci95_pa),
        mu_factor=final.mu_factor,
        mu_cycle=estimate.mu_cycle,
        standard_mu_pa=estimate.mu_pa,
        k_m2=final.next_permeability_m2,
        k_ci95_m2=_calibrated_interval(analysis, k_cycle, final.m) if k_cycle else None,
        m=final.m,
        k_cycle=estimate.k_cycle,
        k_reason=estimate.k_reason,
        standard_k_m2=estimate.k_m2,
        standard_m=params.m,
        skin=skin,
        converged=converged,
        steps=tuple(steps),
        model=model,
        mesh=mesh,
        wall_s=time.perf_counter() - start,
    )


def _step(
    iteration: int,
    mesh: str,
    result: SimulationResult,
    analysis: AnalysisResult,
    mu: float,
    k: float,
    k_cycle: CycleResult | None,
    mu_cycle: CycleResult,
) -> CalibrationStep:
    """What eq. 21 and eq. 22 make of the simulated split, and the re-estimates."""
    geometry, params = analysis.geometry, analysis.params
    mu_split = simulated_cycle(result, mu_cycle.hold.index).split
    factor = split_shear_modulus(mu_split, mu_cycle.hold.pressure_pa, geometry) / mu
    m, next_k = None, None
    if k_cycle is not None:
        k_split = simulated_cycle(result, k_cycle.hold.index).split
        if not k_split.creep_detected:
            raise SimulatorError(
                f"the simulated hold at {k_cycle.hold.pressure_pa / PA_PER_MMHG:.0f} mmHg "
                f"shows no creep with k = {k:.3g} m²: M cannot be calibrated on it"
            )
        simulated_k = split_permeability(
            k_split, k_cycle.hold.pressure_pa, geometry, params.m, params.viscosity_pa_s
        )
        m = params.m * simulated_k / k  # eq. 22 is ∝ 1/M: the M that returns k
        next_k = k_cycle.k_m2 * params.m / m
    return CalibrationStep(
        iteration=iteration,
        mesh=mesh,
        shear_modulus_pa=mu,
        permeability_m2=k,
        mu_factor=factor,
        m=m,
        next_shear_modulus_pa=mu_cycle.mu_pa / factor,
        next_permeability_m2=next_k,
        wall_s=math.nan,
    )


def next_point(steps: list[CalibrationStep]) -> tuple[float, float | None]:
    """The (μ, k) to simulate next: the plain fixed-point step x → G(x), or, right after a
    plain step, its extrapolation along the plain path.

    The plain step contracts the error (in ln μ, ln k) by the dominant eigenvalue λ of the
    fixed-point map: slowly where eq. 21's misestimate or M depends strongly on μ or k (on
    a thin layer under stiff skin f grows from 1.3 to 3 as the tissue softens, λ ≈ 0.75).
    Two consecutive plain steps u₁, u₂ estimate λ = u₂·u₁ / u₁·u₁, and the limit of the
    plain path, G + λ/(1 − λ) u₂, is simulated next (λ clamped to [−0.5, LAMBDA_MAX]).
    The extrapolation follows the plain path, which converges from the standard estimate
    to the physically right fixed point; a quasi-Newton step can instead land on a second
    one (a stiffer, far more permeable tissue reproduces the same split on a thin layer),
    which is why none is taken. Steps across the first iteration's cheaper mesh are not
    used: its small offset would spoil the estimate of λ."""
    with_k = steps[-1].next_permeability_m2 is not None

    def point(s: CalibrationStep) -> tuple[np.ndarray, np.ndarray]:
        x = [s.shear_modulus_pa] + ([s.permeability_m2] if with_k else [])
        g = [s.next_shear_modulus_pa] + ([s.next_permeability_m2] if with_k else [])
        return np.log(x), np.log(g)

    x, g = point(steps[-1])
    target = g
    if len(steps) >= 2 and steps[-2].mesh == steps[-1].mesh:
        x0, g0 = point(steps[-2])
        if np.allclose(g0, x):  # the last simulation was the plain step from the one before
            u1, u2 = g0 - x0, g - x
            if u1 @ u1 > 0:
                lam = float(np.clip((u2 @ u1) / (u1 @ u1), -0.5, LAMBDA_MAX))
                target = g + lam / (1.0 - lam) * u2
    mu, *k = np.exp(target).tolist()
    return mu, (k[0] if with_k else None)


def _share(progress: Callable[[float], None] | None, iteration: int):
    """Progress of one simulation as its share of the at most MAX_ITERATIONS."""
    if progress is None:
        return None
    return lambda fraction: progress((iteration - 1 + fraction) / MAX_ITERATIONS)
