"""Backward-Euler time stepping of a section under a pressure history.

Each step solves the nonlinear system with Newton from a predictor: the
previous solution, extrapolated while the load rate is unchanged; under a
periodic loading (a regimen's cycles), once a period has been run, the previous
solution plus the increment of the same step one period earlier. Successive
cycles differ only by the slow drift of the consolidation, so that increment
carries the undrained response to every change of the load rate, which a linear
extrapolation cannot; it saves a third of the Newton iterations and half the
factorisations of a cycle (a 4-chamber sequential regimen). A step
whose Newton iteration fails is cut in half, up to a limit; a wall-time limit
is checked before every Newton solve (each is bounded by its iteration and
backtracking limits), so that a simulation never runs on unbounded. Either
limit stops the run with a SimulationFailedError that says when and why.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from estimator.units import PA_PER_MMHG
from simulator.constitutive import Formulation
from simulator.errors import SimulationFailedError, SimulationTimeoutError, SimulatorError
from simulator.kernel import Evaluation, PoroelasticKernel
from simulator.newton import (
    NewtonSolver,
    NotConvergedError,
    SingularSystemError,
    SolverStats,
    Tolerances,
)
from simulator.physics import Physics
from simulator.spaces import Spaces

MAX_STEP_CUTS = 4
PHASE_MATCH = 1e-9  # two times a whole number of periods apart within this share of it
# The chamber pressure at a time: one for every loaded facet, or one per chamber.
Pressure = Callable[[float], float | np.ndarray]


def _highest_mmhg(pressure: Pressure, t_s: float) -> float:
    return float(np.max(pressure(t_s))) / PA_PER_MMHG


@dataclass(frozen=True)
class SolverLimits:
    """How far a simulation may go before it gives up: ``max_step_cuts`` halvings of a step
    whose Newton iteration fails, and ``wall_time_s`` seconds of wall time (None: no
    limit), of which ``spent_s`` were used up before (by set-up, or earlier simulations of
    one calibration)."""

    max_step_cuts: int = MAX_STEP_CUTS
    wall_time_s: float | None = None
    spent_s: float = 0.0

    def after(self, spent_s: float) -> SolverLimits:
        """The limits for what follows once ``spent_s`` more of the wall time is used up."""
        return dataclasses.replace(self, spent_s=self.spent_s + spent_s)

    def __post_init__(self) -> None:
        if not (isinstance(self.max_step_cuts, int) and 0 <= self.max_step_cuts <= 20):
            raise SimulatorError(
                f"the number of step cuts must be an integer from 0 to 20, got "
                f"{self.max_step_cuts!r}"
            )
        if self.wall_time_s is not None and not (
            math.isfinite(self.wall_time_s) and self.wall_time_s > 0
        ):
            raise SimulatorError(
                f"the wall-time limit must be a positive number of seconds, got "
                f"{self.wall_time_s!r}"
            )


@dataclass
class History:
    """What is kept of every accepted step (per radian where a volume)."""

    t_s: list[float] = field(default_factory=list)
    control_u_r_m: list[float] = field(default_factory=list)
    tissue_volume_change_m3: list[float] = field(default_factory=list)
    outflow_m3: list[float] = field(default_factory=list)
    fields: dict[float, np.ndarray] = field(default_factory=dict)
    chamber_u_r_m: list[np.ndarray] = field(default_factory=list)  # at each chamber's middle
    max_pore_pressure_pa: list[float] = field(default_factory=list)
    steps: int = 0
    min_tissue_j: float = 1.0
    max_closed_share: float = 0.0  # largest share of the tissue volume with J < 1 − φ


class LastPeriod:
    """The accepted solutions of the last period of a periodic loading, by time: what the
    periodic predictor looks up."""

    def __init__(self, period_s: float, pressure: Pressure):
        self.period_s = period_s
        self.pressure = pressure
        self._tolerance_s = PHASE_MATCH * period_s
        self._t: list[float] = []
        self._x: list[np.ndarray] = []

    def add(self, t_s: float, x: np.ndarray) -> None:
        """Keep the solution at ``t_s``; forget those that no later step can look up."""
        self._t.append(t_s)
        self._x.append(x)
        stale = bisect.bisect_left(self._t, t_s - self.period_s - self._tolerance_s)
        del self._t[:stale], self._x[:stale]

    def _at(self, t_s: float) -> np.ndarray | None:
        i = bisect.bisect_left(self._t, t_s - self._tolerance_s)
        if i < len(self._t) and abs(self._t[i] - t_s) <= self._tolerance_s:
            return self._x[i]
        return None

    def increment(self, t0: float, t1: float) -> np.ndarray | None:
        """x(t1 − T) − x(t0 − T), where the run has both and the pressures there were those
        at t0 and t1; else None."""
        before, after = self._at(t0 - self.period_s), self._at(t1 - self.period_s)
        if before is None or after is None:
            return None
        for t in (t0, t1):
            if not np.allclose(
                self.pressure(t - self.period_s), self.pressure(t), rtol=1e-9, atol=1e-9
            ):
                return None
        return np.asarray(after - before)


def tolerances(spaces: Spaces) -> Tolerances:
    """Residual floors: 1e-7 of a 1-mmHg load on the section's outer surface, and 1e-10 of
    the tissue volume."""
    mesh = spaces.section.mesh
    extent = mesh.p.max(axis=1) - mesh.p.min(axis=1)
    force = PA_PER_MMHG * mesh.p[0].max() * extent[1]
    volume = float(spaces.cells.porous_weight.sum())
    n_force = int(np.count_nonzero(np.unique(spaces.reduced[: spaces.u_basis.N]) >= 0))
    return Tolerances(1e-7 * force, 1e-10 * volume, n_force, spaces.n_free)


class TimeStepper:
    """Integrates one formulation on one section through a time grid."""

    def __init__(
        self,
        spaces: Spaces,
        formulation: Formulation,
        stats: SolverStats | None = None,
        limits: SolverLimits | None = None,
        physics: Physics | None = None,
        porosity: float = 0.05,
    ):
        self.spaces = spaces
        self.limits = limits or SolverLimits()
        self._deadline = math.inf
        self.kernel = PoroelasticKernel(spaces, formulation, physics, porosity)
        self.stats = stats or SolverStats()
        self.newton = NewtonSolver(
            tolerances(spaces), constant_tangent=self.kernel.constant_tangent, stats=self.stats
        )

    def _step(
        self,
        x_guess: np.ndarray,
        volume_prev: np.ndarray,
        pressure_pa: float | np.ndarray,
        t1: float,
        dt: float,
    ) -> tuple[np.ndarray, Evaluation]:
        if time.perf_counter() > self._deadline:
            raise SimulationTimeoutError(
                f"the wall-time limit of {self.limits.wall_time_s:g} s was reached before "
                "the simulated test was over",
                t_s=t1 - dt,
            )

        def evaluate(y: np.ndarray, tangent: bool) -> Evaluation:
            return self.kernel.evaluate(y, volume_prev, pressure_pa, dt, tangent)

        return self.newton.solve(evaluate, self.spaces.expand, x_guess, dt)

    def _advance(
        self,
        x: np.ndarray,
        volume_prev: np.ndarray,
        t0: float,
        t1: float,
        pressure: Pressure,
        guess: np.ndarray,
        cuts: int = 0,
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Solution at t1 from t0, cutting the step on failure; returns (x, outflow, J − 1 at
        the cell quadrature points), the last from the converged evaluation."""
        try:
            x_new, evaluation = self._step(guess, volume_prev, pressure(t1), t1, t1 - t0)
            dilatation = evaluation.dilatation
            if dilatation is None:
                dilatation = self.kernel.dilatation(x_new)
            outflow = float(evaluation.residual_full[self.spaces.drained_p].sum())
            return x_new, outflow, dilatation
        except SingularSystemError as error:
            raise SimulationFailedError(
                f"{error}, at a chamber pressure of {_highest_mmhg(pressure, t1):.1f} mmHg",
                t_s=t1,
                step_cuts=cuts,
            ) from None
        except NotConvergedError as error:
            if cuts >= self.limits.max_step_cuts:
                force, volume = error.norms
                inverted = "" if math.isfinite(force) else " (an element turned inside out)"
                raise SimulationFailedError(
                    f"Newton did not converge even with the step cut {cuts} times, to "
                    f"{t1 - t0:.3g} s, at a chamber pressure of "
                    f"{_highest_mmhg(pressure, t1):.1f} mmHg ({error}{inverted}; residuals "
                    f"{force:.3g} N and {volume:.3g} m³ per radian, tolerances "
                    f"{self.newton.tol.force:.3g} and {self.newton.tol.volume:.3g})",
                    t_s=t1,
                    force_residual=force,
                    volume_residual=volume,
                    step_cuts=cuts,
                ) from error
        mid = 0.5 * (t0 + t1)
        x_mid, out_a, dilatation_mid = self._advance(x, volume_prev, t0, mid, pressure, x, cuts + 1)
        volume_mid = self.kernel.volume(x_mid, dilatation_mid)
        x_end, out_b, dilatation = self._advance(
            x_mid, volume_mid, mid, t1, pressure, x_mid, cuts + 1
        )
        return x_end, out_a + out_b, dilatation

    def _record(
        self, history: History, t: float, x: np.ndarray, dilatation: np.ndarray, outflow: float
    ) -> None:
        history.t_s.append(t)
        history.control_u_r_m.append(float(x[self.spaces.control_dof]))
        history.tissue_volume_change_m3.append(
            float(np.sum(dilatation * self.spaces.cells.porous_weight))
        )
        history.outflow_m3.append(outflow)
        history.chamber_u_r_m.append(x[self.spaces.chamber_dofs])
        n_u = self.spaces.u_basis.N
        history.max_pore_pressure_pa.append(float(np.max(x[n_u:])))

    def run(
        self,
        times_s: np.ndarray,
        pressure: Pressure,
        *,
        field_times_s: tuple[float, ...] = (),
        progress: Callable[[float], None] | None = None,
        stop: Callable[[History], bool] | None = None,
        period_s: float | None = None,
    ) -> History:
        """Integrate from rest at ``times_s[0]``; fields are kept at the listed times.
        ``pressure(t)`` is one pressure on every loaded facet or one per chamber; ``stop``,
        asked after every step, ends the run early when it says so; ``period_s``: the
        pressure program repeats with this period (the periodic predictor), or None.
        SimulationFailedError when a step cannot be solved within the limits."""
        if self.limits.wall_time_s is not None:
            left = self.limits.wall_time_s - self.limits.spent_s
            self._deadline = time.perf_counter() + left
        last_period = None if period_s is None else LastPeriod(period_s, pressure)
        try:
            return self._run(times_s, pressure, field_times_s, progress, stop, last_period)
        finally:
            self.newton.release()

    def _run(
        self,
        times_s: np.ndarray,
        pressure: Pressure,
        field_times_s: tuple[float, ...],
        progress: Callable[[float], None] | None,
        stop: Callable[[History], bool] | None,
        last_period: LastPeriod | None,
    ) -> History:
        history = History()
        x = np.zeros(self.spaces.n_full)
        x_prev, rate_prev = x, None
        if last_period is not None:
            last_period.add(float(times_s[0]), x)
        volume = self.kernel.volume(x)
        self._record(history, float(times_s[0]), x, self.kernel.dilatation(x), 0.0)
        before = np.r_[np.nan, times_s[:-2]]
        for t0, t1, t_before in zip(times_s[:-1], times_s[1:], before, strict=True):
            rate = (pressure(t1) - pressure(t0)) / (t1 - t0)
            guess = x
            periodic = None if last_period is None else last_period.increment(t0, t1)
            if periodic is not None:
                guess = x + periodic
            elif rate_prev is not None and np.allclose(rate, rate_prev, rtol=1e-9, atol=1e-9):
                guess = x + (t1 - t0) / (t0 - t_before) * (x - x_prev)
            x_new, outflow, dilatation = self._advance(x, volume, t0, t1, pressure, guess)
            if last_period is not None:
                last_period.add(float(t1), x_new)
            x_prev, x, rate_prev = x, x_new, rate
            volume = self.kernel.volume(x, dilatation)
            history.min_tissue_j = min(history.min_tissue_j, self._min_tissue_j(dilatation))
            history.max_closed_share = max(history.max_closed_share, self._closed(dilatation))
            self._record(history, float(t1), x, dilatation, history.outflow_m3[-1] + outflow)
            history.steps += 1
            if any(np.isclose(t1, field_times_s)):
                history.fields[float(t1)] = x.copy()
            if progress is not None:
                progress((t1 - times_s[0]) / (times_s[-1] - times_s[0]))
            if stop is not None and stop(history):
                break
        return history

    def _min_tissue_j(self, volume: np.ndarray) -> float:
        return float(np.min(volume[self.spaces.section.is_tissue])) + 1.0

    def _closed(self, dilatation: np.ndarray) -> float:
        """The share of the tissue volume compacted beyond its fluid content, J < 1 − φ."""
        weight = self.spaces.cells.tissue_weight
        closed = dilatation + 1.0 < 1.0 - self.kernel.porosity
        return float(np.sum(weight * closed) / np.sum(weight))
