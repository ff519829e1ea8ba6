"""The upload page's fields, read and checked with the API's own rules.

The numbers become ``AnalysisParameters`` (the schema the API's upload builds) and
are checked by the estimator as the upload will be; the limb fields go through
``RecordingUpdate`` (the API's schema for them). Every problem is kept per field,
in words, so that the page can show it next to the field it concerns.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from pydantic import ValidationError

from app.analysis.parameters import AnalysisParameters, parse_pressures
from app.recordings.models import ChamberTest, Limb
from app.recordings.schemas import RecordingUpdate
from estimator.errors import AnalysisError, GeometryError

GEOMETRY_FIELDS = ("circumference_mm", "re_mm", "r0_mm", "thickness_mm", "b_mm", "chamber_width_mm")
NUMBER_FIELDS = (*GEOMETRY_FIELDS, "m")
TEXT_FIELDS = (
    *NUMBER_FIELDS,
    "test",
    "pressures",
    "limb",
    "affected",
    "gauge_site_cm",
    "map",
    "allow_duplicate",
)
GEOMETRY_SLOT = "geometry"  # problems of the geometry as a whole (e.g. R_0 ≥ R_e)


@dataclass
class ParameterFields:
    """The analysis parameters as typed, and what is wrong with them."""

    values: dict[str, str]
    errors: dict[str, str] = field(default_factory=dict)
    numbers: dict[str, float | None] = field(default_factory=dict)
    parameters: AnalysisParameters | None = None

    @property
    def pressures_mmhg(self) -> tuple[float, ...] | None:
        return None if "pressures" in self.errors else _pressures_or_none(self.values)

    @property
    def initial_circumference_mm(self) -> float | None:
        """The tape circumference (for a file whose circumference is in % change)."""
        if self.parameters is not None:
            return self.parameters.initial_circumference_mm()
        typed = self.numbers.get("circumference_mm")
        return typed if typed is not None and typed > 0 else None


@dataclass
class UploadFields(ParameterFields):
    """The whole upload form: the parameters and what is said about the limb."""

    limb: Limb | None = None
    affected: bool | None = None
    gauge_site_cm: float | None = None

    @property
    def column_map(self) -> str | None:
        return self.values.get("map", "").strip() or None

    @property
    def allow_duplicate(self) -> bool:
        """The uploader confirmed a second copy of a file the visit already holds."""
        return self.values.get("allow_duplicate") == "true"


def typed_values(form: Mapping[str, object]) -> dict[str, str]:
    """The text fields of a submitted form (a file or a missing field reads as empty)."""
    values = {name: form.get(name) for name in TEXT_FIELDS}
    return {name: v.strip() if isinstance(v, str) else "" for name, v in values.items()}


def read_parameters(form: Mapping[str, object]) -> ParameterFields:
    """The parameter fields of ``form``, checked as the API and the estimator check them."""
    fields = ParameterFields(values=typed_values(form))
    _check_parameters(fields)
    return fields


def read_upload(form: Mapping[str, object]) -> UploadFields:
    """Every field of the upload form, checked; ``errors`` is empty when it can be stored."""
    fields = UploadFields(values=typed_values(form))
    _check_parameters(fields)
    _check_limb(fields)
    return fields


def _check_parameters(fields: ParameterFields) -> None:
    for name in NUMBER_FIELDS:
        fields.numbers[name] = _number(fields, name)
    try:
        pressures = parse_pressures(fields.values["pressures"] or None)
    except ValueError as error:
        fields.errors["pressures"] = str(error).removeprefix("pressures: ")
        pressures = None
    test = fields.values["test"] or ChamberTest.TWO_CHAMBER.value
    if test not in {t.value for t in ChamberTest}:
        fields.errors["test"] = "Choose two-chamber or single."
    if fields.errors:
        return
    given = {name: v for name, v in fields.numbers.items() if v is not None}
    try:
        parameters = AnalysisParameters(pressures_mmhg=pressures, test=test, **given)
    except ValidationError as error:
        for problem in error.errors():
            name = str(problem["loc"][0]) if problem["loc"] else GEOMETRY_SLOT
            fields.errors.setdefault(name, _sentence(problem["msg"]))
        return
    try:
        parameters.check()
    except GeometryError as error:
        fields.errors[GEOMETRY_SLOT] = _sentence(str(error))
        return
    except AnalysisError as error:
        name = "m" if str(error).startswith("M =") else "pressures"
        fields.errors[name] = _sentence(str(error))
        return
    fields.parameters = parameters


def _check_limb(fields: UploadFields) -> None:
    limb, affected = fields.values["limb"], fields.values["affected"]
    if limb not in {v.value for v in Limb}:
        fields.errors["limb"] = "Choose the left or the right leg."
    if affected not in {"true", "false"}:
        fields.errors["affected"] = "Say whether this leg is affected."
    gauge = _number(fields, "gauge_site_cm")
    if {"limb", "affected", "gauge_site_cm"} & fields.errors.keys():
        return
    try:
        checked = RecordingUpdate(limb=limb, affected=affected == "true", gauge_site_cm=gauge)
    except ValidationError as error:
        for problem in error.errors():
            fields.errors[str(problem["loc"][0])] = _sentence(problem["msg"])
        return
    fields.limb, fields.affected, fields.gauge_site_cm = (
        checked.limb,
        checked.affected,
        checked.gauge_site_cm,
    )


def _number(fields: ParameterFields, name: str) -> float | None:
    """The field as a number (a decimal comma is accepted); None when left empty."""
    text = fields.values[name].replace(",", ".")
    if not text:
        return None
    try:
        return float(text)
    except ValueError:
        fields.errors[name] = f"{fields.values[name]!r} is not a number."
        return None


def _pressures_or_none(values: Mapping[str, str]) -> tuple[float, ...] | None:
    try:
        return parse_pressures(values.get("pressures") or None)
    except ValueError:
        return None


def _sentence(message: str) -> str:
    text = message.strip()
    return text[:1].upper() + text[1:] + ("" if text.endswith(".") else ".")
