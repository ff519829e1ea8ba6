"""What a compression regimen is predicted to do to the patient's tissue, per cycle and per
session (METHOD.md section 6's model under a regimen's chambers).

The regimen is simulated cycle by cycle until the cycles repeat: once the fluid expressed
in a cycle changes by less than ``steady_tolerance`` from the cycle before and the tissue
ends the cycle holding the fluid it started with (a periodic steady state), the rest of
the session is taken to repeat the last simulated cycle. Where the drainage time constant
is long against the session, the tissue keeps compacting from cycle to cycle and the whole
session is simulated.

The volume expressed in a cycle is the fluid that leaves the section through its
proximal end Z = L while the cycle runs (the outflow summed over the steps in which it
is outward), for the whole circumference of the patient's limb (the axisymmetric flux
integrated over 2π). The model has no lymphatic uptake: what is not carried away
flows back while the chambers are deflated, which the net volume per cycle shows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from simulator.errors import SimulatorError
from simulator.materials import Tissue, lame_parameters
from simulator.regimen import Regimen
from simulator.simulation import Scenario, SimulationResult, simulate
from simulator.stepping import History, SolverLimits

M3_PER_ML = 1e-6
STEADY_TOLERANCE = 0.005
MIN_CYCLES = 2  # a periodic state is a cycle like the one before it


@dataclass(frozen=True)
class CyclePrediction:
    """One simulated cycle; volumes in m³ for the whole limb, displacements in m (negative
    inward), one per chamber, at the chamber's middle on the outer surface."""

    index: int
    expressed_m3: float
    net_m3: float
    peak_pore_pressure_pa: float
    end_pore_pressure_pa: float
    peak_u_r_m: tuple[float, ...]
    end_u_r_m: tuple[float, ...]


@dataclass(frozen=True)
class DrainageTime:
    """The consolidation time of the drainage path and what a hold lets out of a steady one."""

    time_constant_s: float
    hold_s: float
    hold_share: float  # U(hold): the share of the steady hold's outflow a hold lets out

    def sentence(self) -> str:
        """E.g. "a 30 s hold lets out 3.7 % of what a steady hold would (drainage time
        constant 7.6 h)"."""
        tau = self.time_constant_s
        shown = f"{tau / 3600:.1f} h" if tau >= 3600 else f"{tau / 60:.1f} min"
        return (
            f"a {self.hold_s:g} s hold lets out {100 * self.hold_share:.1f} % of what a "
            f"steady hold would (drainage time constant {shown})"
        )


@dataclass(frozen=True)
class Prediction:
    regimen: Regimen
    cycles: tuple[CyclePrediction, ...]
    cycles_in_session: int
    steady: bool  # the cycles reached a periodic steady state before the session ended
    free_fluid_m3: float
    drainage: DrainageTime
    mass_balance_error: float  # max |ΔV + outflow| over the run, as a share of the expressed
    result: SimulationResult

    @property
    def cycles_simulated(self) -> int:
        return len(self.cycles)

    @property
    def expressed_per_session_m3(self) -> float:
        """The simulated cycles, and the last of them repeated for the rest of the session."""
        simulated = sum(c.expressed_m3 for c in self.cycles)
        return (
            simulated + (self.cycles_in_session - len(self.cycles)) * self.cycles[-1].expressed_m3
        )

    @property
    def free_fluid_share_per_cycle(self) -> float:
        """The last cycle's expressed volume as a share of the loaded tissue's free fluid."""
        return self.cycles[-1].expressed_m3 / self.free_fluid_m3

    @property
    def peak_pore_pressure_pa(self) -> float:
        return max(c.peak_pore_pressure_pa for c in self.cycles)

    def cumulative_expressed(self) -> tuple[np.ndarray, np.ndarray]:
        """Cumulative expressed volume (m³) against time over the session: the simulated
        steps, then the last cycle's volume added at each further cycle's end."""
        t, outward = _outward(self.result)
        n_sim, cycle = len(self.cycles), self.regimen.cycle_s
        ends = cycle * np.arange(n_sim + 1, self.cycles_in_session + 1)
        extra = outward[-1] + self.cycles[-1].expressed_m3 * np.arange(1, ends.size + 1)
        return np.concatenate([t, ends]), np.concatenate([outward, extra])

    def to_json(self) -> dict[str, object]:
        """SI inside, mL, kPa and mm at this boundary."""
        return {
            "cycles_simulated": self.cycles_simulated,
            "cycles_in_session": self.cycles_in_session,
            "steady": self.steady,
            "volume_ml_per_session": self.expressed_per_session_m3 / M3_PER_ML,
            "volume_ml_per_cycle": [c.expressed_m3 / M3_PER_ML for c in self.cycles],
            "net_volume_ml_per_cycle": [c.net_m3 / M3_PER_ML for c in self.cycles],
            "free_fluid_ml": self.free_fluid_m3 / M3_PER_ML,
            "free_fluid_share_per_cycle": self.free_fluid_share_per_cycle,
            "peak_pore_pressure_kpa": self.peak_pore_pressure_pa / 1e3,
            "pore_pressure_kpa_per_cycle": [
                {"peak": c.peak_pore_pressure_pa / 1e3, "end": c.end_pore_pressure_pa / 1e3}
                for c in self.cycles
            ],
            "radial_displacement_mm_per_cycle": [
                {"peak": [u * 1e3 for u in c.peak_u_r_m], "end": [u * 1e3 for u in c.end_u_r_m]}
                for c in self.cycles
            ],
            "drainage_time_constant_s": self.drainage.time_constant_s,
            "hold_s": self.drainage.hold_s,
            "hold_share_of_steady": self.drainage.hold_share,
            "drainage_note": self.drainage.sentence(),
            "mass_balance_error": self.mass_balance_error,
            "wall_s": self.result.wall_s,
        }


def constrained_modulus_pa(tissue: Tissue) -> float:
    """The drained skeleton's constrained (oedometric) modulus λ + 2μ."""
    mu, lam = lame_parameters(tissue.youngs_modulus_pa, tissue.poisson_ratio)
    return lam + 2.0 * mu


def drainage_time_constant_s(tissue: Tissue, drainage_length_m: float) -> float:
    """τ = η H² / (k M_d): Terzaghi's consolidation time of a layer drained at one end over a
    path H (Terzaghi 1925; Wang, Theory of Linear Poroelasticity, 2000, eq. 6.21: the
    consolidation coefficient c = k M_d / η with M_d = λ + 2μ drained, time factor
    T = c t / H²)."""
    c = tissue.permeability_m2 * constrained_modulus_pa(tissue) / tissue.viscosity_pa_s
    return drainage_length_m**2 / c


def consolidation_degree(time_factor: float, terms: int = 200) -> float:
    """Terzaghi's average degree of consolidation U(T) = 1 − Σ 2/M² exp(−M² T),
    M = π (2m + 1) / 2: the share of the steady outflow let out by time T = t/τ. Early on
    (T < 0.05) its short-time form 2 √(T/π), exact there to e^(−1/T), which the truncated
    series is not."""
    if time_factor < 0.05:
        return float(2.0 * np.sqrt(max(time_factor, 0.0) / np.pi))
    m = np.pi * (2.0 * np.arange(terms) + 1.0) / 2.0
    return float(1.0 - np.sum(2.0 / m**2 * np.exp(-(m**2) * time_factor)))


def drainage_time(tissue: Tissue, drainage_length_m: float, hold_s: float) -> DrainageTime:
    tau = drainage_time_constant_s(tissue, drainage_length_m)
    return DrainageTime(tau, hold_s, consolidation_degree(hold_s / tau))


def _outward(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """Step times and the outflow through Z = L summed over the steps where it is outward."""
    steps = np.diff(result.outflow_m3)
    return result.t_s, np.concatenate([[0.0], np.cumsum(np.maximum(steps, 0.0))])


def _cycle_ends(t_s: np.ndarray, cycle_s: float) -> np.ndarray:
    """Indices of the steps that end whole cycles."""
    k = np.round(t_s / cycle_s)
    return np.flatnonzero((k >= 1) & np.isclose(t_s, k * cycle_s, rtol=0, atol=1e-6 * cycle_s))


def _cycles(result: SimulationResult, cycle_s: float) -> list[CyclePrediction]:
    t, outward = _outward(result)
    ends = _cycle_ends(t, cycle_s)
    starts = np.r_[0, ends[:-1]]
    out = []
    for n, (a, b) in enumerate(zip(starts, ends, strict=True)):
        window = slice(a, b + 1)
        u = result.chamber_u_r_m[window]
        out.append(
            CyclePrediction(
                index=n,
                expressed_m3=float(outward[b] - outward[a]),
                net_m3=float(result.outflow_m3[b] - result.outflow_m3[a]),
                peak_pore_pressure_pa=float(np.max(result.max_pore_pressure_pa[window])),
                end_pore_pressure_pa=float(result.max_pore_pressure_pa[b]),
                peak_u_r_m=tuple(float(v) for v in u.min(axis=0)),
                end_u_r_m=tuple(float(v) for v in result.chamber_u_r_m[b]),
            )
        )
    return out


def _steady(expressed: list[float], net: list[float], tolerance: float) -> bool:
    """Whether the last cycle repeats the one before: its expressed volume changed by at most
    ``tolerance`` of itself, and the tissue's fluid content came back to where the cycle
    started it (the net outflow at most ``tolerance`` of the expressed). The first alone
    would take a slow drift through its turning point for a steady state."""
    if len(expressed) < MIN_CYCLES:
        return False
    last, before = expressed[-1], expressed[-2]
    scale = tolerance * abs(last)
    return abs(last - before) <= scale and abs(net[-1]) <= scale


class _SteadyWatch:
    """Asked after every step: sums the outward flow per cycle and says stop once the
    cycles repeat."""

    def __init__(self, cycle_s: float, tolerance: float | None):
        self.cycle_s, self.tolerance = cycle_s, tolerance
        self.outward = self.cycle_start = self.outflow_start = 0.0
        self.expressed: list[float] = []
        self.net: list[float] = []
        self.steady = False

    def __call__(self, history: History) -> bool:
        self.outward += max(history.outflow_m3[-1] - history.outflow_m3[-2], 0.0)
        t = history.t_s[-1]
        k = round(t / self.cycle_s)
        if k < 1 or abs(t - k * self.cycle_s) > 1e-6 * self.cycle_s:
            return False
        self.expressed.append(self.outward - self.cycle_start)
        self.net.append(history.outflow_m3[-1] - self.outflow_start)
        self.cycle_start, self.outflow_start = self.outward, history.outflow_m3[-1]
        self.steady = self.tolerance is not None and _steady(
            self.expressed, self.net, self.tolerance
        )
        return self.steady


def free_fluid_m3(scenario: Scenario, regimen: Regimen) -> float:
    """The pore fluid of the tissue under the chambers: porosity × the tissue layer's
    volume (inside the skin) over the chambers' widths."""
    g, skin = scenario.geometry, scenario.skin
    tissue_outer = g.outer_radius_m - (skin.thickness_m if skin else 0.0)
    widths = sum(c.width_m for c in regimen.chambers)
    return scenario.tissue.porosity * math.pi * (tissue_outer**2 - g.core_radius_m**2) * widths


def predict(
    scenario: Scenario,
    *,
    steady_tolerance: float | None = STEADY_TOLERANCE,
    progress: Callable[[float], None] | None = None,
    limits: SolverLimits | None = None,
) -> Prediction:
    """Simulate ``scenario``'s regimen until a periodic steady state (``steady_tolerance``
    None: the whole session) and predict the session from it."""
    regimen = scenario.regimen
    if regimen is None:
        raise SimulatorError("a prediction needs a regimen")
    cycle_s = regimen.cycle_s
    watch = _SteadyWatch(cycle_s, steady_tolerance)
    result = simulate(scenario, progress=progress, limits=limits, stop=watch)
    cycles = _cycles(result, cycle_s)
    if not cycles:
        raise SimulatorError("the simulation ended before its first cycle")
    n_session = regimen.cycles_in_session
    total_expressed = max(float(_outward(result)[1][-1]), 1e-300)
    balance = np.abs(result.tissue_volume_change_m3 + result.outflow_m3).max() / total_expressed
    drainage_length = scenario.loading.loaded_length_m + scenario.geometry.drainage_length_m
    return Prediction(
        regimen=regimen,
        cycles=tuple(cycles),
        cycles_in_session=n_session,
        steady=watch.steady,
        free_fluid_m3=free_fluid_m3(scenario, regimen),
        drainage=drainage_time(scenario.tissue, drainage_length, regimen.hold_s),
        mass_balance_error=float(balance),
        result=result,
    )
