"""The columns of the cohort export: one list that drives the query and the data dictionary.

Each column is an SQL expression over the run, its recording, visit and
patient. Nothing here identifies a patient: the study code stands for them,
and visit dates appear only as days since their first visit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sqlalchemy import Boolean, Float, Integer, SQLColumnExpression, String, func, select
from sqlalchemy.orm import aliased
from sqlalchemy.types import TypeEngine

from app.analysis.models import AnalysisRun
from app.analysis.reported import reported_source_of_run
from app.analysis.result import StoredAnalysis, StoredCycle, StoredEstimate, StoredRecording
from app.exports.sql import (
    DaysBetween,
    JsonJoin,
    JsonLength,
    JsonPart,
    JsonValue,
    boolean_text,
    safe_text,
)
from app.jobs.models import RunStatus
from app.patients.models import Patient
from app.recordings.models import Recording
from app.recordings.parameters import PARAMETERS, Parameter
from app.simulations.models import SimulationRun
from app.simulations.service import latest_succeeded_calibrations
from app.visits.models import Visit

# The clinical protocol holds at most four pressures (50, 80, 100, 120 mmHg);
# ``n_cycles`` shows when a recording held more than the export has columns for.
MAX_CYCLES = 4
LIST_SEPARATOR = ";"
FLAG_SEPARATOR = " | "

# Each result read once per row: a stored result is compressed, and reading
# every value from the column would decompress it again for each; the
# subquery's copy is decompressed once (OFFSET 0 keeps it from being inlined).
RESULTS = (
    select(
        AnalysisRun.id.label("run_id"),
        JsonPart(AnalysisRun.__table__.c.result, ()).label("result"),
    )
    .where(AnalysisRun.status == RunStatus.SUCCEEDED.value)
    .offset(0)
    .subquery("results")
)

# The run's latest succeeded calibration (the query joins it outer: most runs have none).
LATEST_CALIBRATION = latest_succeeded_calibrations().subquery("latest_calibration")
CALIBRATION = aliased(SimulationRun, name="calibration")

FIRST_VISIT = (
    select(Visit.patient_id, func.min(Visit.visit_at).label("first_visit_at"))
    .group_by(Visit.patient_id)
    .subquery("first_visit")
)


@dataclass(frozen=True)
class ExportColumn:
    name: str
    kind: str  # "text", "integer", "number" or "boolean"
    unit: str
    description: str
    expression: SQLColumnExpression[Any]


def text(name: str, description: str, expression: SQLColumnExpression[Any]) -> ExportColumn:
    return ExportColumn(name, "text", "", description, safe_text(expression))


def number(
    name: str, unit: str, description: str, expression: SQLColumnExpression[Any]
) -> ExportColumn:
    return ExportColumn(name, "number", unit, description, expression)


def integer(name: str, description: str, expression: SQLColumnExpression[Any]) -> ExportColumn:
    return ExportColumn(name, "integer", "", description, expression)


def boolean(name: str, description: str, expression: SQLColumnExpression[Any]) -> ExportColumn:
    return ExportColumn(name, "boolean", "", description, boolean_text(expression))


CYCLES, ESTIMATE = StoredAnalysis.key("cycles"), StoredAnalysis.key("result")


def cycle_path(i: int, name: str) -> tuple[str | int, ...]:
    """Where a value of the ``i``-th cycle sits in a stored result."""
    return (CYCLES, i, StoredCycle.key(name))


def cycle(i: int, name: str, type_: TypeEngine[Any] | None = None) -> SQLColumnExpression[Any]:
    """A value of the ``i``-th cycle of the result (a number unless ``type_`` says otherwise)."""
    return JsonValue(RESULTS.c.result, cycle_path(i, name), type_ or Float())


def headline(name: str, type_: TypeEngine[Any]) -> SQLColumnExpression[Any]:
    return JsonValue(RESULTS.c.result, (ESTIMATE, StoredEstimate.key(name)), type_)


def parameter_column(parameter: Parameter) -> ExportColumn:
    """A run's input, from its stored parameters (a list as one cell, ';' separated)."""
    name, described = parameter.export_name, parameter.shown.description
    path = (parameter.name,)
    if parameter.kind == "list":
        return text(name, described, JsonJoin(AnalysisRun.parameters, path, LIST_SEPARATOR))
    if parameter.kind == "choice":
        return text(name, described, JsonValue(AnalysisRun.parameters, path, String()))
    return number(
        name, parameter.shown.unit, described, JsonValue(AnalysisRun.parameters, path, Float())
    )


def _cycle_columns(i: int) -> list[ExportColumn]:
    n, hold = f"cycle{i + 1}", f"Hold {i + 1}:"
    return [
        number(
            f"{n}_pressure_mmhg",
            "mmHg",
            f"{hold} chamber pressure",
            cycle(i, "pressure_mmhg"),
        ),
        number(
            f"{n}_delta_c_undrained_mm",
            "mm",
            f"{hold} undrained drop ΔC_u",
            cycle(i, "delta_c_undrained_mm"),
        ),
        number(
            f"{n}_delta_c_drained_mm",
            "mm",
            f"{hold} drained creep ΔC_d",
            cycle(i, "delta_c_drained_mm"),
        ),
        boolean(
            f"{n}_creep_detected",
            f"{hold} creep distinguishable from noise",
            cycle(i, "creep_detected", type_=Boolean()),
        ),
        number(
            f"{n}_mu_kpa",
            "kPa",
            f"{hold} shear modulus μ (METHOD.md eq. 21)",
            cycle(i, "mu_kpa"),
        ),
        number(
            f"{n}_mu_kpa_eq20",
            "kPa",
            f"{hold} μ, zero axial force closure (eq. 20)",
            cycle(i, "mu_kpa_eq20"),
        ),
        number(
            f"{n}_k_m2",
            "m²",
            f"{hold} permeability k (eq. 22); empty without creep",
            cycle(i, "k_m2"),
        ),
        text(
            f"{n}_flags",
            f"{hold} flags, ' | ' separated",
            JsonJoin(RESULTS.c.result, cycle_path(i, "flags"), FLAG_SEPARATOR),
        ),
    ]


COLUMNS: tuple[ExportColumn, ...] = (
    text("study_code", "Pseudonymous patient code", Patient.study_code),
    number(
        "days_since_baseline",
        "days",
        "Visit time since the patient's first visit",
        DaysBetween(Visit.visit_at, FIRST_VISIT.c.first_visit_at),
    ),
    integer(
        "visit_utc_offset_min",
        "UTC offset of the visit's local time (time of day)",
        Visit.visit_utc_offset_min,
    ),
    text("limb", "left or right", Recording.limb),
    boolean("affected", "The measured limb is affected", Recording.affected),
    text("diagnosis", "Diagnosis", Patient.diagnosis),
    text("stage", "ISL lymphedema stage (0, I, II, III)", Patient.stage),
    integer("analysis_run_id", "Analysis run", AnalysisRun.id),
    integer("recording_id", "Recording analysed", Recording.id),
    *(parameter_column(parameter) for parameter in PARAMETERS),
    number("gauge_site_cm", "cm", "Gauge site above the malleolus", Recording.gauge_site_cm),
    integer("n_cycles", "Holds found", JsonLength(RESULTS.c.result, (CYCLES,))),
    *(column for i in range(MAX_CYCLES) for column in _cycle_columns(i)),
    number("mu_kpa", "kPa", "Headline shear modulus μ", AnalysisRun.mu_kpa),
    number("mu_ci95_low_kpa", "kPa", "μ 95 % interval, lower", AnalysisRun.mu_ci95_low_kpa),
    number("mu_ci95_high_kpa", "kPa", "μ 95 % interval, upper", AnalysisRun.mu_ci95_high_kpa),
    integer("mu_cycle", "Hold that gave μ (0-based)", headline("mu_cycle", Integer())),
    number("k_m2", "m²", "Headline permeability k", AnalysisRun.k_m2),
    number("k_ci95_low_m2", "m²", "k 95 % interval, lower", AnalysisRun.k_ci95_low_m2),
    number("k_ci95_high_m2", "m²", "k 95 % interval, upper", AnalysisRun.k_ci95_high_m2),
    integer("k_cycle", "Hold that gave k (0-based)", headline("k_cycle", Integer())),
    text("k_status", "determined or not_determinable", AnalysisRun.k_status),
    text("k_reason", "Why k is not determinable", headline("k_reason", String())),
    text(
        "recording_warnings",
        "Repairs the reader made, ' | ' separated",
        JsonJoin(
            RESULTS.c.result,
            (StoredAnalysis.key("recording"), StoredRecording.key("warnings")),
            FLAG_SEPARATOR,
        ),
    ),
    text("estimator_version", "Estimator that computed the run", AnalysisRun.estimator_version),
    integer(
        "simulation_run_id",
        "The run's reported calibration, else its latest succeeded calibration against the "
        "model; the calibrated columns are empty without one",
        CALIBRATION.id,
    ),
    number(
        "mu_calibrated_kpa",
        "kPa",
        "μ corrected for the skin by the calibration (METHOD.md section 6)",
        CALIBRATION.mu_calibrated_kpa,
    ),
    number(
        "mu_calibrated_ci95_low_kpa",
        "kPa",
        "Calibrated μ 95 % interval, lower",
        CALIBRATION.mu_calibrated_ci95_low_kpa,
    ),
    number(
        "mu_calibrated_ci95_high_kpa",
        "kPa",
        "Calibrated μ 95 % interval, upper",
        CALIBRATION.mu_calibrated_ci95_high_kpa,
    ),
    number(
        "k_calibrated_m2",
        "m²",
        "k at the patient's calibrated M (eq. 22); empty without creep",
        CALIBRATION.k_calibrated_m2,
    ),
    number(
        "k_calibrated_ci95_low_m2",
        "m²",
        "Calibrated k 95 % interval, lower",
        CALIBRATION.k_calibrated_ci95_low_m2,
    ),
    number(
        "k_calibrated_ci95_high_m2",
        "m²",
        "Calibrated k 95 % interval, upper",
        CALIBRATION.k_calibrated_ci95_high_m2,
    ),
    number("m_calibrated", "", "The patient's calibrated M (eq. 22)", CALIBRATION.m_calibrated),
    number(
        "rmse_mm",
        "mm",
        "RMSE over the holds of the calibrated re-simulation against the measured curve",
        CALIBRATION.rmse_mm,
    ),
    text(
        "simulator_version",
        "Simulator that computed the calibration",
        CALIBRATION.simulator_version,
    ),
    text("ipc_mode", "IPC mode in effect", Visit.ipc_mode),
    integer("ipc_chambers", "IPC chambers", Visit.ipc_chambers),
    text(
        "ipc_pressures_mmhg",
        "IPC pressure per chamber, distal first, ';' separated",
        JsonJoin(Visit.ipc_pressures_mmhg, (), LIST_SEPARATOR),
    ),
    number("ipc_inflation_s", "s", "IPC inflation time", Visit.ipc_inflation_s),
    number("ipc_hold_s", "s", "IPC hold time", Visit.ipc_hold_s),
    number("ipc_deflation_s", "s", "IPC deflation time", Visit.ipc_deflation_s),
    number("ipc_session_min", "min", "IPC session length", Visit.ipc_session_min),
    integer("ipc_sessions_per_day", "IPC sessions per day", Visit.ipc_sessions_per_day),
    text("bandaging", "Bandaging in effect", Visit.bandaging),
    text("stockings", "Compression stockings in effect", Visit.stockings),
    text(
        "reported",
        "Which values are reported for the recording: standard (mu_kpa, k_m2) or calibrated "
        "(mu_calibrated_kpa, k_calibrated_m2); empty for a run that is not reported",
        reported_source_of_run(AnalysisRun.__table__),
    ),
)

HEADER = tuple(column.name for column in COLUMNS)
# The columns whose cells are text, quoted in the CSV whatever they hold.
TEXT_COLUMNS = tuple(column.name for column in COLUMNS if column.kind in ("text", "boolean"))
DICTIONARY_HEADER = ("column", "type", "unit", "description")


def dictionary_rows() -> list[tuple[str, str, str, str]]:
    return [(c.name, c.kind, c.unit, c.description) for c in COLUMNS]
