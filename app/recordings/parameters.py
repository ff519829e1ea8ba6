"""The inputs of one estimation besides the raw file: limb geometry, test type, the constant M
and the protocol pressures, in one list.

``AnalysisParameters`` is stored with every run, so that a run can be repeated exactly
and a re-analysis with other values never changes what an older run used. Each field
carries how people name it (``Shown``); ``PARAMETERS`` reads the fields with their
names, labels, units, defaults and bounds, and everything that asks for, shows or
exports the parameters is derived from it: the API's upload form and re-analysis request
(``parameter_fields``), the upload and re-analysis pages, the labels of a run's inputs
and the cohort export's columns. A new parameter is one field here.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import annotated_types
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidatorFunctionWrapHandler,
    WrapValidator,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from app.core.schemas import Text
from app.core.validation import parse_pressures
from app.recordings.models import ChamberTest
from estimator.analysis import AnalysisParams
from estimator.geometry import Geometry

PositiveMm = Annotated[float, Field(gt=0, allow_inf_nan=False)]


def range_named(high: float, unit: str) -> WrapValidator:
    """A positive number's bounds checked with the range named in the refusal.

    The upper bounds are physical and generous for any human limb and any chamber: a
    value beyond them is a typing slip (or an attack), refused at the door rather than
    failing the analysis with an internal error.
    """

    def in_range(value: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        try:
            return handler(value)
        except ValidationError:
            raise PydanticCustomError(
                "out_of_range",
                "must be a number above 0 and at most {high}{unit}",
                {"high": f"{high:g}", "unit": f" {unit}" if unit else ""},
            ) from None

    return WrapValidator(in_range)


CircumferenceMm = Annotated[
    float, Field(gt=0, le=2000, allow_inf_nan=False), range_named(2000, "mm")
]
RadiusMm = Annotated[float, Field(gt=0, le=320, allow_inf_nan=False), range_named(320, "mm")]
ChamberMm = Annotated[float, Field(gt=0, le=1000, allow_inf_nan=False), range_named(1000, "mm")]
PressureMmhg = Annotated[float, Field(gt=0, le=300, allow_inf_nan=False), range_named(300, "mmHg")]
ESTIMATOR_DEFAULTS = AnalysisParams()
PRESSURES_MAX_CHARS = 200


@dataclass(frozen=True)
class Shown:
    """How one parameter is named and asked for.

    ``label`` names it on a record (the analysis page, the report); ``form_label`` beside
    its form field, where that reads differently ("or outer radius R_e"); ``description``
    in the cohort export's data dictionary and the API's documentation. Members of a
    ``group`` are alternatives: a new value for one replaces the whole group. A list is
    typed as text (``"50,80,100"``) under ``form_name``; ``limits`` is the range the
    estimator accepts where it is narrower than the field's own bounds; the file is read
    again when a parameter that ``reads_file`` changes.
    """

    label: str
    description: str
    unit: str = ""
    form_label: str | None = None
    hint: str | None = None
    fieldset: Literal["geometry", "model"] = "model"
    group: str | None = None
    form_name: str | None = None
    export_name: str | None = None
    choices: tuple[tuple[str, str], ...] = ()
    limits: tuple[float, float] | None = None
    reads_file: bool = False  # the reader needs it (a circumference in % change becomes mm)


class AnalysisParameters(BaseModel):
    """Everything besides the raw file that determines a run's result."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    circumference_mm: Annotated[
        CircumferenceMm | None,
        Shown(
            "Circumference C₀ (tape)",
            "Tape circumference C_0, if given",
            unit="mm",
            form_label="Circumference C₀",
            hint="by tape, at the gauge site",
            fieldset="geometry",
            group="outer size",
            reads_file=True,
        ),
    ] = None
    re_mm: Annotated[
        RadiusMm | None,
        Shown(
            "Outer radius R_e",
            "Outer radius R_e, if given",
            unit="mm",
            form_label="or outer radius R_e",
            fieldset="geometry",
            group="outer size",
            reads_file=True,
        ),
    ] = None
    r0_mm: Annotated[
        RadiusMm | None,
        Shown(
            "Core radius R₀",
            "Core radius R_0, if given",
            unit="mm",
            hint="bone and muscle, from imaging",
            fieldset="geometry",
            group="core size",
        ),
    ] = None
    thickness_mm: Annotated[
        RadiusMm | None,
        Shown(
            "Layer thickness R_e − R₀",
            "Tissue layer R_e − R_0, if given",
            unit="mm",
            form_label="or layer thickness",
            hint="R_e − R₀",
            fieldset="geometry",
            group="core size",
        ),
    ] = None
    b_mm: Annotated[ChamberMm, Shown("Drainage length b", "Drainage length b", unit="mm")] = 30.0
    chamber_width_mm: Annotated[
        ChamberMm, Shown("Chamber width W", "Chamber width W", unit="mm")
    ] = 90.0
    test: Annotated[
        ChamberTest,
        Shown(
            "Test",
            "two-chamber or single",
            form_label="Test type",
            hint="two-chamber: fluid leaves one way",
            choices=(("two-chamber", "Two-chamber"), ("single", "Single chamber")),
        ),
    ] = ChamberTest.TWO_CHAMBER
    m: Annotated[
        float,
        Field(gt=0, le=1, allow_inf_nan=False),
        range_named(1, ""),
        Shown(
            "Calibration constant M",
            "Calibration constant M (eq. 22)",
            limits=ESTIMATOR_DEFAULTS.m_range,
        ),
    ] = ESTIMATOR_DEFAULTS.m
    pressures_mmhg: Annotated[
        tuple[PressureMmhg, ...] | None,
        Shown(
            "Protocol pressures",
            "Protocol pressures used without a pressure channel, ';' separated",
            unit="mmHg",
            hint="only for a file without a pressure channel, e.g. 50,80,100",
            form_name="pressures",
            export_name="protocol_pressures_mmhg",
        ),
    ] = None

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
        for group in GROUPS.values():
            if any(changes.get(name) is not None for name in group):
                merged.update(dict.fromkeys(group))
        merged.update({name: value for name, value in changes.items() if value is not None})
        return AnalysisParameters.model_validate(merged)


Kind = Literal["number", "choice", "list"]


@dataclass(frozen=True)
class Parameter:
    """One field of ``AnalysisParameters`` with what is needed to ask for it and show it."""

    name: str
    shown: Shown
    kind: Kind
    default: Any
    minimum: float | None  # the field's own bounds (the estimator may accept less)
    maximum: float | None

    @property
    def form_name(self) -> str:
        return self.shown.form_name or self.name

    @property
    def export_name(self) -> str:
        return self.shown.export_name or self.name

    @property
    def form_label(self) -> str:
        return self.shown.form_label or self.shown.label

    @property
    def short_label(self) -> str:
        """The label without its parenthesis, for a line of changes ("Calibration constant M")."""
        return self.shown.label.split(" (")[0]

    @property
    def required(self) -> bool:
        """A number with a default: the form has it filled in and may not be emptied."""
        return self.kind == "number" and self.default is not None

    @property
    def bounds(self) -> tuple[float | None, float | None]:
        """What a form field may hold: the estimator's range where it is narrower."""
        return self.shown.limits or (self.minimum, self.maximum)

    @property
    def hint(self) -> str | None:
        """The form's hint; a defaulted number names its default (and its range)."""
        if not self.required:
            return self.shown.hint
        unit = f" {self.shown.unit}" if self.shown.unit else ""
        hint = f"default {form_text(self.default)}{unit}"
        if self.shown.limits is not None:
            low, high = self.shown.limits
            hint += f"; calibrated range {form_text(low)}–{form_text(high)}"
        return hint

    def form_value(self, parameters: AnalysisParameters) -> str:
        """The parameter as a form shows it ("" when not given)."""
        return form_text(getattr(parameters, self.name))


def form_text(value: Any) -> str:
    """A value as typed in a form: 30 rather than 30.0, a list as ``50,80,100``."""
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return ",".join(form_text(item) for item in value)
    return str(getattr(value, "value", value))


def _bounds(field: FieldInfo) -> tuple[float | None, float | None]:
    """The numeric bounds of a field, wherever its annotation nests them."""
    found: list[Any] = list(field.metadata)
    pending: list[Any] = [field.annotation]
    while pending:
        annotation = pending.pop()
        for argument in typing.get_args(annotation):
            if isinstance(argument, FieldInfo):
                found += argument.metadata
            elif not isinstance(argument, str | int | float):
                pending.append(argument)
    low = high = None
    for constraint in found:
        if isinstance(constraint, annotated_types.Gt | annotated_types.Ge):
            low = float(getattr(constraint, "gt", getattr(constraint, "ge", 0.0)))
        if isinstance(constraint, annotated_types.Lt | annotated_types.Le):
            high = float(getattr(constraint, "lt", getattr(constraint, "le", 0.0)))
    return low, high


def _is_list(annotation: Any) -> bool:
    return typing.get_origin(annotation) is tuple or any(
        _is_list(argument) for argument in typing.get_args(annotation)
    )


def _kind(field: FieldInfo, shown: Shown) -> Kind:
    if shown.choices:
        return "choice"
    return "list" if _is_list(field.annotation) else "number"


def _parameters() -> tuple[Parameter, ...]:
    listed = []
    for name, field in AnalysisParameters.model_fields.items():
        shown = next(item for item in field.metadata if isinstance(item, Shown))
        low, high = _bounds(field)
        listed.append(Parameter(name, shown, _kind(field, shown), field.default, low, high))
    return tuple(listed)


def _groups(parameters: tuple[Parameter, ...]) -> dict[str, tuple[str, ...]]:
    groups: dict[str, tuple[str, ...]] = {}
    for parameter in parameters:
        if parameter.shown.group:
            groups[parameter.shown.group] = (*groups.get(parameter.shown.group, ()), parameter.name)
    return groups


PARAMETERS = _parameters()
BY_NAME = {parameter.name: parameter for parameter in PARAMETERS}
GROUPS = _groups(PARAMETERS)  # the alternatives: "outer size" (C₀ or R_e), "core size"


def parameter_fields() -> dict[str, Any]:
    """The parameters as the API takes them: each optional, under its form name, for
    ``pydantic.create_model`` (the upload form, the re-analysis request). Left out means
    "the default" at upload and "as uploaded" in a re-analysis; the values are checked
    by ``AnalysisParameters`` afterwards, so that a refusal names the problem in words."""
    fields: dict[str, Any] = {}
    for parameter in PARAMETERS:
        unit = f" ({parameter.shown.unit})" if parameter.shown.unit else ""
        described = Field(None, description=f"{parameter.shown.description}{unit}")
        annotation: Any = {
            "number": float,
            "choice": ChamberTest,
            "list": Annotated[str, Text(PRESSURES_MAX_CHARS)],
        }[parameter.kind]
        fields[parameter.form_name] = (annotation | None, described)
    return fields


def typed_changes(values: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters given under their form names (``pressures`` as typed text), as field
    values; those left out are not in the answer. ValueError for pressures that are not a
    list of positive numbers."""
    changes = {}
    for parameter in PARAMETERS:
        value = values.get(parameter.form_name)
        if parameter.kind == "list" and isinstance(value, str):
            value = parse_pressures(value)
        if value is not None:
            changes[parameter.name] = value
    return changes
