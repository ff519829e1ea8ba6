"""The limb and chamber geometry of one test (METHOD.md section 2), validated."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from estimator.errors import GeometryError
from estimator.units import M_PER_MM

TestType = Literal["two-chamber", "single"]
TEST_TYPES: tuple[str, ...] = ("two-chamber", "single")


@dataclass(frozen=True)
class Geometry:
    """Radii and lengths in metres.

    ``outer_radius_m`` is R_e (from the tape circumference before the test),
    ``core_radius_m`` is R_0 (the undeformable core), ``drainage_length_m`` is
    b and ``chamber_width_m`` is W.
    """

    outer_radius_m: float
    core_radius_m: float
    drainage_length_m: float = 0.030
    chamber_width_m: float = 0.090
    test: TestType = "two-chamber"

    def __post_init__(self) -> None:
        _require_positive("R_e", self.outer_radius_m * 1e3)
        _require_positive("R_0", self.core_radius_m * 1e3)
        _require_positive("b", self.drainage_length_m * 1e3)
        _require_positive("W", self.chamber_width_m * 1e3)
        if self.test not in TEST_TYPES:
            raise GeometryError(
                f"unknown test type {self.test!r}: expected one of {', '.join(TEST_TYPES)}"
            )
        if self.core_radius_m >= self.outer_radius_m:
            raise GeometryError(
                f"the core radius R_0 = {self.core_radius_m * 1e3:.1f} mm must be smaller than "
                f"the outer radius R_e = {self.outer_radius_m * 1e3:.1f} mm"
            )

    @property
    def loaded_half_length_m(self) -> float:
        """B: W for a two-chamber test (one-sided drainage), W/2 for a single chamber."""
        return self.chamber_width_m if self.test == "two-chamber" else self.chamber_width_m / 2

    @property
    def layer_thickness_m(self) -> float:
        """The oedematous layer R_e − R_0."""
        return self.outer_radius_m - self.core_radius_m

    @classmethod
    def from_inputs(
        cls,
        *,
        circumference_mm: float | None = None,
        re_mm: float | None = None,
        r0_mm: float | None = None,
        thickness_mm: float | None = None,
        b_mm: float = 30.0,
        chamber_width_mm: float = 90.0,
        test: str = "two-chamber",
    ) -> Geometry:
        """Build from clinical inputs: R_e = C_0/(2π) from the tape circumference, or R_e
        itself; R_0 itself, or R_0 = R_e − thickness."""
        re = _exactly_one("the outer size", circumference_mm=circumference_mm, re_mm=re_mm)
        if re[0] == "circumference_mm":
            _require_positive("the circumference C_0", re[1])
            outer_mm = re[1] / (2 * math.pi)
        else:
            outer_mm = _require_positive("R_e", re[1])
        core = _exactly_one("the core size", r0_mm=r0_mm, thickness_mm=thickness_mm)
        if core[0] == "thickness_mm":
            core_mm = outer_mm - _require_positive("the layer thickness", core[1])
            if core_mm <= 0:
                raise GeometryError(
                    f"the layer thickness {core[1]:g} mm is not smaller than the outer radius "
                    f"R_e = {outer_mm:.1f} mm"
                )
        else:
            core_mm = _require_positive("R_0", core[1])
        return cls(
            outer_radius_m=outer_mm * M_PER_MM,
            core_radius_m=core_mm * M_PER_MM,
            drainage_length_m=_require_positive("b", b_mm) * M_PER_MM,
            chamber_width_m=_require_positive("W", chamber_width_mm) * M_PER_MM,
            test=test,  # type: ignore[arg-type]
        )


LABELS = {
    "circumference_mm": "the circumference C_0",
    "re_mm": "the outer radius R_e",
    "r0_mm": "the core radius R_0",
    "thickness_mm": "the layer thickness",
}


def _exactly_one(what: str, **values: float | None) -> tuple[str, float]:
    given = [(name, value) for name, value in values.items() if value is not None]
    if len(given) != 1:
        names = " or ".join(LABELS[name] for name in values)
        count = "both were" if given else "neither was"
        raise GeometryError(f"{what}: give exactly one of {names} ({count} given)")
    return given[0]


def _require_positive(name: str, value_mm: float) -> float:
    try:
        number = float(value_mm)
    except (TypeError, ValueError):
        raise GeometryError(f"{name} must be a number, got {value_mm!r}") from None
    if not math.isfinite(number) or number <= 0:
        raise GeometryError(f"{name} must be a finite positive number of mm, got {value_mm!r}")
    return number
