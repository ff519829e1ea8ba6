"""Simulating a chamber test: the public entry point of the simulator (METHOD.md section 6)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from estimator.cycles import Hold
from estimator.geometry import Geometry
from estimator.recording import Recording
from estimator.split import HoldSplit
from estimator.units import M_PER_MM, PA_PER_MMHG
from simulator.constitutive import FORMULATIONS
from simulator.curve import circumference_m, resample, simulated_recording, split_holds
from simulator.errors import SimulatorError
from simulator.loading import Loading, chamber_test_loading
from simulator.materials import Skin, Tissue
from simulator.newton import SolverStats
from simulator.physics import Physics
from simulator.protocol import Protocol, TimeSteps
from simulator.readout import READOUT_LABELS, Readout, ReadoutName, read_holds
from simulator.regimen import Regimen
from simulator.section import limb_section
from simulator.spaces import Spaces, build_spaces
from simulator.stepping import History, SolverLimits, TimeStepper
from simulator.validity import check_crush, check_scenario, compaction_warnings
from simulator.version import __version__


@dataclass(frozen=True)
class Scenario:
    """Everything a simulation depends on."""

    geometry: Geometry
    tissue: Tissue = field(default_factory=Tissue)
    skin: Skin | None = field(default_factory=Skin)
    protocol: Protocol = field(default_factory=Protocol.standard)
    model: str = "finite"
    mesh: str = "default"
    time_steps: TimeSteps = field(default_factory=TimeSteps)
    field_times_s: tuple[float, ...] = ()
    physics: Physics = field(default_factory=Physics)
    # A compression regimen in place of the chamber test's protocol: its chambers from Z = 0
    # and the geometry's drainage length b beyond the last.
    regimen: Regimen | None = None

    def __post_init__(self) -> None:
        if self.model not in FORMULATIONS:
            raise SimulatorError(f"model must be one of {sorted(FORMULATIONS)}, got {self.model!r}")
        check_scenario(
            self.geometry, self.tissue, self.skin, None if self.regimen else self.protocol
        )
        if self.regimen is not None:
            check_crush(self.geometry, self.tissue, float(self.loading.peak_pressures_pa.max()))

    @property
    def loading(self) -> Loading:
        """What loads the section: the regimen's chambers, or the chamber test's one."""
        if self.regimen is not None:
            return self.regimen.loading()
        return chamber_test_loading(self.protocol, self.geometry.loaded_half_length_m)


@dataclass(frozen=True)
class FieldSnapshot:
    """Displacement and pore pressure at the mesh vertices (reference coordinates) at one time;
    ``triangles`` (3, n) index the vertices, for plotting."""

    t_s: float
    r_m: np.ndarray
    z_m: np.ndarray
    triangles: np.ndarray
    u_r_m: np.ndarray
    u_z_m: np.ndarray
    pore_pressure_pa: np.ndarray


@dataclass(frozen=True)
class CycleResult:
    """One hold of the simulated curve, split as the estimator splits a measured one, and
    read the three ways of ``simulator.readout`` (u_eu from R_e in each)."""

    hold: Hold
    split: HoldSplit
    readouts: dict[ReadoutName, Readout] = field(default_factory=dict)

    @property
    def paper(self) -> Readout:
        """The paper's read-out (METHOD.md sections 4–5): what ``u_eu_m`` and ``u_ed_m`` give."""
        return self.readouts["paper"]

    @property
    def u_eu_m(self) -> float:
        """Undrained inward displacement from R_e, the paper's read-out: ΔC_u / 2π."""
        return self.paper.u_eu_m

    @property
    def u_ed_m(self) -> float:
        """Drained inward displacement over the hold, the paper's read-out: ΔC_d / 2π."""
        return self.paper.u_ed_m

    @property
    def u_eu_baseline_m(self) -> float:
        """Undrained drop from the hold's own pre-load baseline (the estimator's split)."""
        return (self.split.baseline_m - self.split.intercept_m) / (2.0 * math.pi)

    def to_json(self) -> dict[str, object]:
        return {
            "pressure_mmhg": self.hold.pressure_pa / PA_PER_MMHG,
            "u_eu_mm": self.u_eu_m / M_PER_MM,
            "u_ed_mm": self.u_ed_m / M_PER_MM,
            "u_eu_from_baseline_mm": self.u_eu_baseline_m / M_PER_MM,
            "readout": "paper",
            "readouts": {name: r.to_json() for name, r in self.readouts.items()},
            "creep_detected": self.split.creep_detected,
        }


@dataclass(frozen=True)
class SimulationResult:
    scenario: Scenario
    triangles: int
    dofs: int
    steps: int
    stats: SolverStats
    wall_s: float
    t_s: np.ndarray  # step times
    u_r_m: np.ndarray  # radial displacement of the control point (negative inward)
    tissue_volume_change_m3: np.ndarray  # ∫(J − 1) dV over the tissue
    outflow_m3: np.ndarray  # cumulative outflow through Z = L
    recording: Recording  # the curve sampled uniformly, with the pressure channel
    cycles: list[CycleResult]
    fields: list[FieldSnapshot]
    min_tissue_j: float
    warnings: tuple[str, ...]
    chamber_u_r_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))  # (steps, chambers)
    max_pore_pressure_pa: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_json(self) -> dict[str, Any]:
        """The public JSON contract of ``chamberlab simulate --json``."""
        return {
            "simulator_version": __version__,
            "model": self.scenario.model,
            "physics": self.scenario.physics.to_json(),
            "mesh": {"triangles": self.triangles, "dofs": self.dofs},
            "steps": self.steps,
            "newton_iterations": self.stats.newton_iterations,
            "wall_s": self.wall_s,
            "readouts": dict(READOUT_LABELS),
            "cycles": [c.to_json() for c in self.cycles],
            "series": {
                "t_s": self.t_s.tolist(),
                "u_r_mm": (self.u_r_m / M_PER_MM).tolist(),
                "circumference_change_mm": (2.0 * math.pi * self.u_r_m / M_PER_MM).tolist(),
            },
            "min_tissue_j": self.min_tissue_j,
            "warnings": list(self.warnings),
        }


def _snapshot(spaces: Spaces, t: float, x: np.ndarray) -> FieldSnapshot:
    mesh, n_u = spaces.section.mesh, spaces.u_basis.N
    vertex_dofs = spaces.u_basis.nodal_dofs
    return FieldSnapshot(
        t_s=t,
        r_m=mesh.p[0].copy(),
        z_m=mesh.p[1].copy(),
        triangles=mesh.t.copy(),
        u_r_m=x[vertex_dofs[0]],
        u_z_m=x[vertex_dofs[1]],
        pore_pressure_pa=x[n_u + spaces.p_basis.nodal_dofs[0]],
    )


def _rising(cycles: list[CycleResult]) -> tuple[str, ...]:
    """A warning for each hold whose circumference rises over the hold (u_ed ≤ 0 by the
    paper's read-out). It is the model's own physics, not a numerical artefact: right after
    the undrained drop the tissue near the drained chamber edge consolidates first and takes
    up load, and the surface at the control point rebounds outward for a while (the effect
    Mandel's slab shows, tests/simulator/test_mandel.py) before the creep sets in; on a very
    soft tissue, or with a permeability that closes with compaction, the rebound can
    outweigh the creep of a hold. No M is calibrated on such a hold."""
    return tuple(
        f"hold {c.hold.index + 1} ({c.hold.pressure_pa / PA_PER_MMHG:.0f} mmHg): the "
        f"circumference rises over the hold (u_ed = {c.u_ed_m / M_PER_MM:+.3f} mm): the "
        "outward rebound after the undrained drop outweighs the creep; no k or M can be "
        "read from it"
        for c in cycles
        if c.u_ed_m <= 0
    )


def simulate(
    scenario: Scenario,
    *,
    progress: Callable[[float], None] | None = None,
    limits: SolverLimits | None = None,
    stop: Callable[[History], bool] | None = None,
) -> SimulationResult:
    """Simulate the chamber test of ``scenario`` (or its regimen) and split each hold of the
    control-point curve as the estimator would. ``progress`` receives the fraction of
    simulated time done, ending at 1; ``stop``, asked after every step, ends the run early.
    SimulationFailedError (a SimulatorError) when a step does not converge within
    ``limits`` or the wall-time limit is reached, SimulatorError for unusable input. A hold
    too short to split is left out of ``cycles``, with a warning that says why; a regimen
    has no holds to split."""
    start = time.perf_counter()
    g = scenario.geometry
    loading = scenario.loading
    section = limb_section(
        outer_radius_m=g.outer_radius_m,
        core_radius_m=g.core_radius_m,
        chambers_m=loading.chambers_m,
        drainage_length_m=g.drainage_length_m,
        tissue=scenario.tissue,
        skin=scenario.skin,
        mesh=scenario.mesh,
        physics=scenario.physics,
    )
    spaces = build_spaces(section)
    protocol = scenario.protocol
    times = np.union1d(loading.step_times(scenario.time_steps), scenario.field_times_s)
    spent = time.perf_counter() - start  # the wall-time limit covers the set-up too
    limits = (limits or SolverLimits()).after(spent)
    stepper = TimeStepper(
        spaces,
        FORMULATIONS[scenario.model],
        limits=limits,
        physics=scenario.physics,
        porosity=scenario.tissue.porosity,
    )
    history = stepper.run(
        times,
        loading.pressure_pa,
        field_times_s=scenario.field_times_s,
        progress=progress,
        stop=stop,
        period_s=loading.period_s,
    )
    t_s, u_r = np.array(history.t_s), np.array(history.control_u_r_m)
    t_rec, u_rec = resample(t_s, u_r)
    recording = simulated_recording(
        t_rec,
        circumference_m(g.outer_radius_m, u_rec),
        loading.pressure_pa(t_rec)[0],
        source=f"chamberlab simulator {__version__} ({scenario.model} model)",
    )
    holds = protocol.holds() if scenario.regimen is None else []
    splits = split_holds(recording, holds)
    start_c = 2.0 * math.pi * g.outer_radius_m
    cycles = [
        CycleResult(h, s, read_holds(recording.t_s, recording.circumference_m, h, s, start_c))
        for h, s in zip(holds, splits, strict=True)
        if isinstance(s, HoldSplit)
    ]
    unsplit = tuple(
        f"{s}; the simulated hold is not split" for s in splits if not isinstance(s, HoldSplit)
    )
    return SimulationResult(
        scenario=scenario,
        triangles=int(section.mesh.t.shape[1]),
        dofs=spaces.n_free,
        steps=history.steps,
        stats=stepper.stats,
        wall_s=time.perf_counter() - start,
        t_s=t_s,
        u_r_m=u_r,
        tissue_volume_change_m3=2.0 * math.pi * np.array(history.tissue_volume_change_m3),
        outflow_m3=2.0 * math.pi * np.array(history.outflow_m3),
        recording=recording,
        cycles=cycles,
        fields=[_snapshot(spaces, t, x) for t, x in sorted(history.fields.items())],
        min_tissue_j=history.min_tissue_j,
        warnings=compaction_warnings(history, scenario) + _rising(cycles) + unsplit,
        chamber_u_r_m=np.array(history.chamber_u_r_m),
        max_pore_pressure_pa=np.array(history.max_pore_pressure_pa),
    )
