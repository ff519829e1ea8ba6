"""The load on the limb section: chambers laid along it and the pressure of each over time
(METHOD.md section 6).

A loading is the general description every simulation runs: chambers numbered distal
to proximal, each a band Z₀ ≤ Z ≤ Z₁ of the outer surface, and a piecewise-linear
pressure program per chamber through common knot times. The chamber test is its
one-chamber case (``Protocol.loading``); a compression regimen lays several chambers
(``simulator.regimen``). The time grid follows the knots as the protocol's always did:
equal short steps where any pressure changes, steps doubling to the cap where all are
steady, the cap through the unloaded lead-in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulator.errors import SimulatorError
from simulator.protocol import Protocol, TimeSteps, segment_times


@dataclass(frozen=True)
class Loading:
    """``chambers_m``: (Z₀, Z₁) of each chamber, distal first, not overlapping;
    ``knots_t_s``: increasing times from 0; ``knots_pa``: the pressure of each chamber at
    each knot, shape (knots, chambers); linear in between, held after the last knot;
    ``period_s``: the program repeats with this period (a regimen's cycle), or None."""

    chambers_m: tuple[tuple[float, float], ...]
    knots_t_s: np.ndarray
    knots_pa: np.ndarray
    period_s: float | None = None

    def __post_init__(self) -> None:
        if not self.chambers_m:
            raise SimulatorError("the loading has no chamber")
        edges = np.array(self.chambers_m, dtype=float)
        if not (
            np.all(np.isfinite(edges))
            and edges[0, 0] >= 0
            and np.all(edges[:, 1] > edges[:, 0])
            and np.all(edges[1:, 0] >= edges[:-1, 1])
        ):
            raise SimulatorError(
                "chambers must be bands of positive width, laid distal to proximal from Z = 0 "
                "without overlap"
            )
        t, p = np.asarray(self.knots_t_s), np.asarray(self.knots_pa)
        if t.ndim != 1 or t.size < 2 or t[0] != 0 or np.any(np.diff(t) < 0):
            raise SimulatorError("the pressure program's knot times must rise from 0")
        if p.shape != (t.size, len(self.chambers_m)) or not np.all(np.isfinite(p)):
            raise SimulatorError(
                "the pressure program needs one finite pressure per chamber and knot"
            )
        if self.period_s is not None:
            check_positive("the period", self.period_s)

    @property
    def n_chambers(self) -> int:
        return len(self.chambers_m)

    @property
    def loaded_length_m(self) -> float:
        """Z of the most proximal chamber's proximal edge."""
        return float(self.chambers_m[-1][1])

    @property
    def duration_s(self) -> float:
        return float(self.knots_t_s[-1])

    @property
    def peak_pressures_pa(self) -> np.ndarray:
        """The highest pressure of each chamber."""
        return np.asarray(np.max(self.knots_pa, axis=0))

    def pressure_pa(self, t_s: float | np.ndarray) -> np.ndarray:
        """The pressure of every chamber at time(s) ``t_s``: shape (chambers, *t_s.shape)."""
        t = np.asarray(self.knots_t_s)
        return np.array([np.interp(t_s, t, column) for column in np.asarray(self.knots_pa).T])

    def step_times(self, steps: TimeSteps | None = None) -> np.ndarray:
        """The time grid, including every knot: the cap through the lead-in before the first
        rise, short steps on every ramp, doubling steps on every steady stretch."""
        steps = steps or TimeSteps()
        dt_ramp = steps.ramp_s / steps.refinement
        dt_max = steps.max_s / steps.refinement
        t, p = np.asarray(self.knots_t_s), np.asarray(self.knots_pa)
        changing = np.any(p[1:] != p[:-1], axis=1)
        first = int(np.argmax(changing)) if np.any(changing) else t.size - 1
        pieces = [segment_times(0.0, float(t[first]), dt_max, dt_max)]
        for n in range(first, t.size - 1):
            cap = dt_ramp if changing[n] else dt_max
            pieces.append(segment_times(float(t[n]), float(t[n + 1]), dt_ramp, cap))
        return np.unique(np.concatenate([[0.0], *pieces]))


def chamber_middles_m(loading: Loading) -> np.ndarray:
    """Z of the middle of each chamber."""
    return np.array([0.5 * (a + b) for a, b in loading.chambers_m])


def check_positive(name: str, value: float) -> float:
    """``value`` if finite and positive, else a SimulatorError naming it."""
    if not (math.isfinite(value) and value > 0):
        raise SimulatorError(f"{name} must be a finite positive number, got {value!r}")
    return value


def chamber_test_loading(protocol: Protocol, loaded_half_length_m: float) -> Loading:
    """The chamber test as a loading: one chamber over 0 ≤ Z ≤ B carrying the protocol's
    pressure (METHOD.md section 6)."""
    knots_t, knots_p = protocol.knots()
    return Loading(((0.0, check_positive("B", loaded_half_length_m)),), knots_t, knots_p[:, None])
