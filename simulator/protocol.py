"""The loading protocol and the backward-Euler time grid that follows it (METHOD.md section 6).

A protocol is a lead-in at zero pressure followed by holds, each a linear
inflation ramp, a plateau, a deflation ramp (as long as the inflation unless a
recording says otherwise) and a deflated pause. A measured test's protocol
comes from the holds the estimator detected in it, with the shift between the
recording's clock and the simulation's. Steps are small on the ramps and grow geometrically through
the plateaus and pauses, up to a cap, so that the step sizes come from a
small set (a constant tangent is then factorised only a few times).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from estimator.cycles import Hold
from estimator.units import PA_PER_MMHG
from simulator.errors import SimulatorError

LEAD_S = 20.0  # the estimator's pre-load baseline window needs 16 s before the first ramp


@dataclass(frozen=True)
class Cycle:
    """One inflation cycle of a protocol (SI units); ``deflate_s`` None: the deflation ramp
    lasts ``ramp_s`` like the inflation."""

    pressure_pa: float
    ramp_s: float
    hold_s: float
    pause_s: float
    deflate_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("pressure_pa", "hold_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise SimulatorError(
                    f"cycle {name} must be a finite positive number, got {value!r}"
                )
        for name in ("ramp_s", "pause_s", "deflation_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise SimulatorError(f"cycle {name} must be finite and non-negative, got {value!r}")

    @property
    def deflation_s(self) -> float:
        return self.ramp_s if self.deflate_s is None else self.deflate_s


@dataclass(frozen=True)
class TimeSteps:
    """Step sizes: ``ramp_s`` on ramps and at the start of plateaus and pauses, growing by
    doubling up to ``max_s``; ``refinement`` divides both."""

    ramp_s: float = 1.0
    max_s: float = 4.0
    refinement: int = 1

    def __post_init__(self) -> None:
        if not (0 < self.ramp_s <= self.max_s and self.refinement >= 1):
            raise SimulatorError(
                "time steps need 0 < ramp step ≤ maximum step and a refinement ≥ 1"
            )


@dataclass(frozen=True)
class Protocol:
    cycles: tuple[Cycle, ...]
    lead_s: float = LEAD_S

    def __post_init__(self) -> None:
        if not self.cycles:
            raise SimulatorError("the protocol has no cycle")

    @classmethod
    def standard(
        cls,
        pressures_mmhg: Sequence[float] = (50.0, 80.0, 100.0),
        *,
        hold_s: float = 180.0,
        ramp_s: float = 5.0,
        pause_s: float = 60.0,
    ) -> Protocol:
        """Equal holds at the given pressures (METHOD.md section 1)."""
        return cls(tuple(Cycle(p * PA_PER_MMHG, ramp_s, hold_s, pause_s) for p in pressures_mmhg))

    @classmethod
    def from_holds(cls, holds: Sequence[Hold]) -> Protocol:
        """The protocol of detected holds, with the lead-in the first hold had (at least
        LEAD_S); see ``recorded_protocol`` for the timing rules."""
        return recorded_protocol(holds, 0.0).protocol

    def holds(self) -> list[Hold]:
        """The cycles as the estimator's holds, on the simulation's clock."""
        out, t = [], self.lead_s
        for index, c in enumerate(self.cycles):
            plateau = t + c.ramp_s
            release = plateau + c.hold_s
            end = release + c.deflation_s + c.pause_s
            out.append(Hold(index, c.pressure_pa, t, plateau, release, end))
            t = end
        return out

    @property
    def duration_s(self) -> float:
        return self.holds()[-1].t_end_s

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """The times and chamber pressures between which P(t) is linear."""
        knots_t, knots_p = [0.0], [0.0]
        for hold, c in zip(self.holds(), self.cycles, strict=True):
            knots_t += [hold.t_inflate_s, hold.t_plateau_s, hold.t_release_s]
            knots_t += [hold.t_release_s + c.deflation_s, hold.t_end_s]
            knots_p += [0.0, c.pressure_pa, c.pressure_pa, 0.0, 0.0]
        return np.array(knots_t), np.array(knots_p)

    def pressure_pa(self, t_s: np.ndarray) -> np.ndarray:
        """Chamber pressure P(t): piecewise linear through the ramps."""
        return np.asarray(np.interp(t_s, *self.knots()))

    def step_times(self, steps: TimeSteps = TimeSteps()) -> np.ndarray:
        """The time grid, including every segment boundary."""
        dt_ramp = steps.ramp_s / steps.refinement
        dt_max = steps.max_s / steps.refinement
        pieces = [segment_times(0.0, self.lead_s, dt_max, dt_max)]
        for hold, c in zip(self.holds(), self.cycles, strict=True):
            deflated = hold.t_release_s + c.deflation_s
            pieces += [
                segment_times(hold.t_inflate_s, hold.t_plateau_s, dt_ramp, dt_ramp),
                segment_times(hold.t_plateau_s, hold.t_release_s, dt_ramp, dt_max),
                segment_times(hold.t_release_s, deflated, dt_ramp, dt_ramp),
                segment_times(deflated, hold.t_end_s, dt_ramp, dt_max),
            ]
        return np.unique(np.concatenate([[0.0], *pieces]))


@dataclass(frozen=True)
class RecordedProtocol:
    """The protocol a recording was run with, on the simulation's clock: simulation time =
    recording time + ``offset_s`` (the simulation starts at rest at 0 with at least LEAD_S
    before the first inflation, which the simulated split needs for its baseline)."""

    protocol: Protocol
    offset_s: float

    def simulation_time_s(self, recording_t_s: np.ndarray) -> np.ndarray:
        return np.asarray(np.asarray(recording_t_s) + self.offset_s)

    def holds(self) -> list[Hold]:
        """The protocol's holds on the recording's clock: the detected holds again."""
        return [
            dataclasses.replace(
                h,
                t_inflate_s=h.t_inflate_s - self.offset_s,
                t_plateau_s=h.t_plateau_s - self.offset_s,
                t_release_s=h.t_release_s - self.offset_s,
                t_end_s=h.t_end_s - self.offset_s,
            )
            for h in self.protocol.holds()
        ]


def recorded_protocol(holds: Sequence[Hold], recording_start_s: float) -> RecordedProtocol:
    """The protocol of the holds the estimator detected in a recording that starts at
    ``recording_start_s``: each hold's actual pressure, inflation ramp, plateau and pause;
    the deflation ramp as long as the inflation but never past the hold's end (so that every
    later hold starts exactly when it was detected); the lead-in the recording had before
    the first inflation, at least LEAD_S. SimulatorError when there is no hold or the holds
    are out of order."""
    if not holds:
        raise SimulatorError("no hold to simulate")
    cycles = []
    for n, hold in enumerate(holds):
        times = [hold.t_inflate_s, hold.t_plateau_s, hold.t_release_s, hold.t_end_s]
        following = holds[n + 1].t_inflate_s if n + 1 < len(holds) else hold.t_end_s
        if not (np.all(np.isfinite(times)) and np.all(np.diff(times) >= 0)):
            raise SimulatorError(
                f"hold {n + 1}: its times (inflation, plateau, release, end = "
                f"{', '.join(f'{t:.1f}' for t in times)} s) are not in order"
            )
        if following < hold.t_end_s - 1e-9:
            raise SimulatorError(
                f"hold {n + 2} starts at {following:.1f} s, before hold {n + 1} ends "
                f"({hold.t_end_s:.1f} s)"
            )
        ramp = hold.t_plateau_s - hold.t_inflate_s
        after = following - hold.t_release_s
        deflate = min(ramp, after)
        cycles.append(Cycle(hold.pressure_pa, ramp, hold.hold_s, after - deflate, deflate))
    lead = max(holds[0].t_inflate_s - recording_start_s, LEAD_S)
    return RecordedProtocol(Protocol(tuple(cycles), lead_s=lead), lead - holds[0].t_inflate_s)


def segment_times(start: float, stop: float, dt_first: float, dt_max: float) -> np.ndarray:
    """Step end times over (start, stop]: doubling from ``dt_first`` to ``dt_max``, then equal
    steps no longer than ``dt_max`` that end exactly at ``stop``."""
    length = stop - start
    if length <= 0:
        return np.zeros(0)
    growth: list[float] = []
    dt = dt_first
    while sum(growth) + dt <= length and dt < dt_max:
        growth.append(dt)
        dt *= 2.0
    remainder = length - sum(growth)
    n = math.ceil(remainder / dt_max - 1e-9) if remainder > 1e-9 * length else 0
    steps = np.array(growth + [remainder / n] * n if n else growth)
    times = start + np.cumsum(steps)
    if times.size:
        times[-1] = stop  # exactly, so that the next segment's start is a grid point
    return np.asarray(times)
