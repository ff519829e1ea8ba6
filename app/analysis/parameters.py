"""The inputs of one estimation: limb geometry, protocol pressures and the constant M.

They are stored with every run, so that a run can be repeated exactly and a
re-analysis with other values never changes what an older run used.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from app.recordings.models import ChamberTest
from estimator.analysis import AnalysisParams
from estimator.geometry import Geometry

PositiveMm = Annotated[float, Field(gt=0, allow_inf_nan=False)]

# The groups of alternatives: a new value for one member replaces the whole group.
OUTER_SIZE = ("circumference_mm", "re_mm")
CORE_SIZE = ("r0_mm", "thickness_mm")


class AnalysisParameters(BaseModel):
    """Everything besides the raw file that determines a run's result."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    circumference_mm: PositiveMm | None = None
    re_mm: PositiveMm | None = None
    r0_mm: PositiveMm | None = None
    thickness_mm: PositiveMm | None = None
    b_mm: PositiveMm = 30.0
    chamber_width_mm: PositiveMm = 90.0
    test: ChamberTest = ChamberTest.TWO_CHAMBER
    m: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = AnalysisParams().m
    pressures_mmhg: tuple[PositiveMm, ...] | None = None

    def geometry(self) -> Geometry:
        """The estimator's geometry; raises ``GeometryError`` when inconsistent."""
        return Geometry.from_inputs(
            circumference_mm=self.circumference_mm,
            re_mm=self.re_mm,
            r0_mm=self.r0_mm,
            thickness_mm=self.thickness_mm,
            b_mm=self.b_mm,
            chamber_width_mm=self.chamber_width_mm,
            test=self.test.value,
        )

    def check(self) -> None:
        """Raise the estimator's own error if it would refuse these parameters."""
        self.geometry()
        self.estimator_params()

    def estimator_params(self) -> AnalysisParams:
        if self.pressures_mmhg is None:
            return AnalysisParams(m=self.m)
        return AnalysisParams(m=self.m, pressures_mmhg=tuple(self.pressures_mmhg))

    def initial_circumference_mm(self) -> float | None:
        """The tape circumference, which lets a reader turn relative changes into millimetres."""
        if self.circumference_mm is not None:
            return self.circumference_mm
        return None if self.re_mm is None else 2 * math.pi * self.re_mm

    def with_changes(self, changes: dict[str, Any]) -> AnalysisParameters:
        """These parameters with ``changes`` applied; a member of a group replaces its group."""
        merged = self.model_dump()
        for group in (OUTER_SIZE, CORE_SIZE):
            if any(changes.get(name) is not None for name in group):
                merged.update(dict.fromkeys(group))
        merged.update({name: value for name, value in changes.items() if value is not None})
        return AnalysisParameters.model_validate(merged)


def parse_pressures(text: str | None) -> tuple[float, ...] | None:
    """Protocol pressures given as ``"50,80,100"`` (mmHg), as on the command line."""
    if text is None or not text.strip():
        return None
    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"pressures: {item.strip()!r} is not a number in mmHg") from None
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f"pressures: {item.strip()!r} must be a positive pressure in mmHg")
        values.append(value)
    return tuple(values)
