"""Intermittent pneumatic compression regimens as loadings of the limb section.

A regimen lays chambers distal to proximal from Z = 0 (each of its own width, with a
common gap between neighbours) and runs cycles of one mode:

* ``sequential``: the chambers inflate one after the other, distal first, each over the
  inflation time and then held for the hold time, staying inflated until the last one
  has been held; then all deflate together;
* ``gradient``: all inflate together to pressures that do not rise distal to proximal;
* ``uniform``: all inflate together to one pressure;

each cycle ending with the deflation ramp and the pause. The session holds as many whole
cycles as fit in its length (at least one). The chamber test is the one-chamber loading
of ``simulator.loading.chamber_test_loading``; a one-chamber regimen is that test at a
single pressure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from estimator.units import PA_PER_MMHG
from simulator.errors import SimulatorError
from simulator.loading import Loading, check_positive

Mode = Literal["sequential", "gradient", "uniform"]
MODES: tuple[Mode, ...] = ("sequential", "gradient", "uniform")
MAX_CHAMBERS = 12
MAX_PRESSURE_PA = 200.0 * PA_PER_MMHG  # a compression pump's range


@dataclass(frozen=True)
class Chamber:
    width_m: float
    pressure_pa: float

    def __post_init__(self) -> None:
        check_positive("the chamber width", self.width_m)
        check_positive("the chamber pressure", self.pressure_pa)
        if self.pressure_pa > MAX_PRESSURE_PA:
            raise SimulatorError(
                f"a chamber pressure of {self.pressure_pa / PA_PER_MMHG:.4g} mmHg is beyond a "
                f"pump's range (at most {MAX_PRESSURE_PA / PA_PER_MMHG:g} mmHg)"
            )


@dataclass(frozen=True)
class Regimen:
    """Chambers distal first; times in s, the gap between neighbouring chambers in m."""

    chambers: tuple[Chamber, ...]
    mode: Mode = "sequential"
    inflation_s: float = 5.0
    hold_s: float = 30.0
    deflation_s: float = 5.0
    pause_s: float = 30.0
    session_s: float = 45.0 * 60.0
    gap_m: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= len(self.chambers) <= MAX_CHAMBERS:
            raise SimulatorError(
                f"a regimen has 1–{MAX_CHAMBERS} chambers, got {len(self.chambers)}"
            )
        if self.mode not in MODES:
            raise SimulatorError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        for name in ("inflation_s", "hold_s", "deflation_s", "pause_s", "session_s"):
            check_positive(name, getattr(self, name))
        if not (math.isfinite(self.gap_m) and self.gap_m >= 0):
            raise SimulatorError(f"the gap must be finite and non-negative, got {self.gap_m!r}")
        pressures = np.array([c.pressure_pa for c in self.chambers])
        if self.mode == "uniform" and np.ptp(pressures) > 0:
            raise SimulatorError("a uniform regimen has one pressure in every chamber")
        if self.mode == "gradient" and np.any(np.diff(pressures) > 0):
            raise SimulatorError(
                "a gradient regimen's pressures must not rise from the distal to the proximal "
                "chamber"
            )

    @property
    def chambers_m(self) -> tuple[tuple[float, float], ...]:
        """(Z₀, Z₁) of each chamber, distal first, from Z = 0."""
        bands, z = [], 0.0
        for c in self.chambers:
            bands.append((z, z + c.width_m))
            z += c.width_m + self.gap_m
        return tuple(bands)

    @property
    def compression_s(self) -> float:
        """From the first inflation to the start of the deflation."""
        n = len(self.chambers) if self.mode == "sequential" else 1
        return n * (self.inflation_s + self.hold_s)

    @property
    def cycle_s(self) -> float:
        return self.compression_s + self.deflation_s + self.pause_s

    @property
    def cycles_in_session(self) -> int:
        """The whole cycles that fit in the session, at least one."""
        return max(1, math.floor(self.session_s / self.cycle_s + 1e-9))

    def _chamber_knots(self, index: int) -> tuple[list[float], list[float]]:
        """One cycle's knots of chamber ``index``, from the cycle's start."""
        start = index * (self.inflation_s + self.hold_s) if self.mode == "sequential" else 0.0
        release = self.compression_s
        p = self.chambers[index].pressure_pa
        return (
            [0.0, start, start + self.inflation_s, release, release + self.deflation_s],
            [0.0, 0.0, p, p, 0.0],
        )

    def loading(self, cycles: int | None = None) -> Loading:
        """The regimen's loading over ``cycles`` cycles (None: the session)."""
        n = self.cycles_in_session if cycles is None else cycles
        if n < 1:
            raise SimulatorError("a loading needs at least one cycle")
        one = [self._chamber_knots(i) for i in range(len(self.chambers))]
        times = np.unique(np.concatenate([t for t, _ in one] + [[self.cycle_s]]))
        cycle_p = np.array([np.interp(times, t, p) for t, p in one]).T
        offsets = self.cycle_s * np.arange(n)
        all_t = (offsets[:, None] + times[None, :]).ravel()
        all_p = np.tile(cycle_p, (n, 1))
        keep = np.r_[True, np.diff(all_t) > 1e-9 * self.cycle_s]  # cycle ends = next starts
        return Loading(self.chambers_m, all_t[keep], all_p[keep], period_s=self.cycle_s)
