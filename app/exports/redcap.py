"""The cohort as REDCap's flat import format, with its data dictionary in REDCap's layout.

One row per record (the patient's study code) and visit event (``visit_1_arm_1``, …, in
visit order), both legs side by side, each leg's numbers from its reported run. Dates
either stay out (days since the first visit only) or are shifted per patient by a secret
offset of 0–364 days, as REDCap's own de-identified export does: the same patient gets
the same shift in every export, so the intervals between visits are kept.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, date, datetime, timedelta, timezone
from enum import StrEnum
from typing import Any

from sqlalchemy import Select, select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.analysis.reported import (
    REPORTED_CHOICE,
    current_choice,
    reported_headline_columns,
    reported_run_id,
)
from app.core.units import SECONDS_PER_DAY
from app.exports.cohort import CohortFilter, csv_text
from app.exports.sql import safe_text
from app.patients.date_shift import date_shift_days
from app.patients.models import Patient
from app.recordings.models import Limb, Recording
from app.visits.models import Visit

FORM = "chamber_test"

# REDCap's data dictionary, column for column, as its import expects the header.
DICTIONARY_HEADER = (
    "Variable / Field Name",
    "Form Name",
    "Section Header",
    "Field Type",
    "Field Label",
    "Choices, Calculations, OR Slider Labels",
    "Field Note",
    "Text Validation Type OR Show Slider Number",
    "Text Validation Min",
    "Text Validation Max",
    "Identifier?",
    "Branching Logic (Show field only if...)",
    "Required Field?",
    "Custom Alignment",
    "Question Number (surveys only)",
    "Matrix Group Name",
    "Matrix Ranking?",
    "Field Annotation",
)


class DateMode(StrEnum):
    NONE = "none"  # no dates: days since the patient's first visit only
    SHIFTED = "date-shifted"


@dataclass(frozen=True)
class Field:
    name: str
    label: str
    type: str = "text"  # REDCap field types: text, notes, dropdown, yesno
    validation: str = ""  # e.g. number, integer, date_ymd
    choices: str = ""
    note: str = ""
    identifier: bool = False
    section: str = ""


K_STATUS_CHOICES = "determined, determined | not_determinable, not determinable"


def limb_fields(limb: str) -> list[Field]:
    leg = f"{limb.capitalize()} leg"
    return [
        Field(f"{limb}_affected", f"{leg}: affected", type="yesno", section=leg),
        Field(
            f"{limb}_mu_kpa",
            f"{leg}: tissue stiffness (shear modulus μ)",
            validation="number",
            note="kPa",
        ),
        Field(
            f"{limb}_mu_low_kpa",
            f"{leg}: μ, 95 % interval, lower end",
            validation="number",
            note="kPa",
        ),
        Field(
            f"{limb}_mu_high_kpa",
            f"{leg}: μ, 95 % interval, upper end",
            validation="number",
            note="kPa",
        ),
        # Scientific notation (1.5e-13): a text field, which REDCap's number check would refuse.
        Field(f"{limb}_k_m2", f"{leg}: fluid mobility (permeability k)", note="m², e.g. 1.5e-13"),
        Field(f"{limb}_k_low_m2", f"{leg}: k, 95 % interval, lower end", note="m²"),
        Field(f"{limb}_k_high_m2", f"{leg}: k, 95 % interval, upper end", note="m²"),
        Field(
            f"{limb}_k_status", f"{leg}: k determined?", type="dropdown", choices=K_STATUS_CHOICES
        ),
        Field(f"{limb}_run_id", f"{leg}: chamberlab analysis run", validation="integer"),
        Field(f"{limb}_version", f"{leg}: chamberlab estimator version"),
    ]


FIELDS: tuple[Field, ...] = (
    Field("record_id", "Study code (pseudonymous)", section="Visit"),
    Field(
        "visit_date",
        "Visit date (shifted per patient)",
        validation="date_ymd",
        note="empty unless exported date-shifted",
        identifier=True,
    ),
    Field("days_since_baseline", "Days since the patient's first visit", validation="number"),
    Field("diagnosis", "Diagnosis"),
    Field("stage", "ISL stage", type="dropdown", choices="0, 0 | I, I | II, II | III, III"),
    Field("ipc_mode", "IPC mode in effect"),
    Field("bandaging", "Bandaging in effect"),
    Field("stockings", "Compression stockings in effect"),
    *(field for limb in Limb for field in limb_fields(limb.value)),
)
HEADER = ("record_id", "redcap_event_name", *(f.name for f in FIELDS[1:]))


def dictionary_rows() -> list[tuple[str, ...]]:
    return [
        (
            f.name,
            FORM,
            f.section,
            f.type,
            f.label,
            f.choices,
            f.note,
            f.validation,
            "",
            "",
            "y" if f.identifier else "",
            "",
            "y" if f.name == "record_id" else "",
            "",
            "",
            "",
            "",
            "",
        )
        for f in FIELDS
    ]


def data_dictionary() -> Iterator[str]:
    return csv_text([DICTIONARY_HEADER, *dictionary_rows()])


def local_day(moment: datetime, offset_min: int) -> date:
    aware = moment if moment.tzinfo else moment.replace(tzinfo=UTC)
    return aware.astimezone(timezone(timedelta(minutes=offset_min))).date()


def _query(filters: CohortFilter) -> Select[*tuple[Any, ...]]:
    query = (
        select(
            Patient.id.label("patient_id"),
            safe_text(Patient.study_code).label("study_code"),
            safe_text(Patient.diagnosis).label("diagnosis"),
            Patient.stage,
            Visit.id.label("visit_id"),
            Visit.visit_at,
            Visit.visit_utc_offset_min,
            safe_text(Visit.ipc_mode).label("ipc_mode"),
            safe_text(Visit.bandaging).label("bandaging"),
            safe_text(Visit.stockings).label("stockings"),
            Recording.limb,
            Recording.affected,
            AnalysisRun.id.label("run_id"),
            # The reported values: a calibration's where a clinician chose one.
            *reported_headline_columns(AnalysisRun.__table__),
            safe_text(AnalysisRun.estimator_version).label("version"),
        )
        .select_from(Recording)
        .join(Visit, Visit.id == Recording.visit_id)
        .join(Patient, Patient.id == Visit.patient_id)
        .join(AnalysisRun, AnalysisRun.id == reported_run_id(Recording.id))
        .outerjoin(REPORTED_CHOICE, current_choice(Recording.id))
    )
    query = filters.narrow(query)
    # The latest recording of a leg at a visit stands for it (as in the trend).
    return query.order_by(Patient.study_code, Visit.visit_at, Visit.id, Recording.id)


def _first_visits(session: Session, patient_ids: set[int]) -> dict[int, datetime]:
    rows = session.execute(
        select(Visit.patient_id, Visit.visit_at).where(Visit.patient_id.in_(patient_ids))
    ).all()
    first: dict[int, datetime] = {}
    for patient_id, visit_at in rows:
        if patient_id not in first or visit_at < first[patient_id]:
            first[patient_id] = visit_at
    return first


def redcap_rows(
    *, session: Session, filters: CohortFilter, dates: DateMode, secret_key: str
) -> list[list[Any]]:
    """The import rows: one per patient and visit with a reported run, in visit order."""
    found = session.execute(_query(filters)).all()
    first = _first_visits(session, {row.patient_id for row in found})
    rows: dict[tuple[int, int], dict[str, Any]] = {}
    events: dict[int, int] = {}
    for row in found:
        key = (row.patient_id, row.visit_id)
        if key not in rows:
            events[row.patient_id] = events.get(row.patient_id, 0) + 1
            shifted = None
            if dates is DateMode.SHIFTED:
                day = local_day(row.visit_at, row.visit_utc_offset_min)
                shifted = day - timedelta(days=date_shift_days(row.patient_id, secret_key))
            since = (row.visit_at - first[row.patient_id]).total_seconds() / SECONDS_PER_DAY
            rows[key] = {
                "record_id": row.study_code,
                "redcap_event_name": f"visit_{events[row.patient_id]}_arm_1",
                "visit_date": shifted.isoformat() if shifted else None,
                "days_since_baseline": round(since, 3),
                "diagnosis": row.diagnosis,
                "stage": row.stage,
                "ipc_mode": row.ipc_mode,
                "bandaging": row.bandaging,
                "stockings": row.stockings,
            }
        limb = row.limb
        rows[key].update(
            {
                f"{limb}_affected": 1 if row.affected else 0,
                f"{limb}_mu_kpa": row.mu_kpa,
                f"{limb}_mu_low_kpa": row.mu_ci95_low_kpa,
                f"{limb}_mu_high_kpa": row.mu_ci95_high_kpa,
                f"{limb}_k_m2": _scientific(row.k_m2),
                f"{limb}_k_low_m2": _scientific(row.k_ci95_low_m2),
                f"{limb}_k_high_m2": _scientific(row.k_ci95_high_m2),
                f"{limb}_k_status": row.k_status,
                f"{limb}_run_id": row.run_id,
                f"{limb}_version": row.version,
            }
        )
    return [[values.get(name) for name in HEADER] for values in rows.values()]


def _scientific(value: float | None) -> str | None:
    return None if value is None else f"{value:.6e}"


def redcap_csv(
    *, session: Session, filters: CohortFilter, dates: DateMode, secret_key: str
) -> Iterator[str]:
    rows = redcap_rows(session=session, filters=filters, dates=dates, secret_key=secret_key)
    return csv_text([HEADER, *rows])
