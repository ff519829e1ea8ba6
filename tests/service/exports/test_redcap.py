"""The cohort in REDCap's flat import format, and its data dictionary in REDCap's layout."""

from __future__ import annotations

import csv
import io
from datetime import date

from sqlalchemy import select

from app.audit.models import AuditEvent
from app.core.db import session_factory
from app.main import API_PREFIX
from app.patients.date_shift import date_shift_days
from tests.service.exports.conftest import MeasuredCourse

# REDCap's data dictionary columns, as its "Data Dictionary" import expects them.
REDCAP_DICTIONARY = [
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
]
VISIT_DAYS = (date(2026, 3, 2), date(2026, 3, 16))  # the course's visits (UTC)


def get_csv(course: MeasuredCourse, path: str, **params: str) -> list[list[str]]:
    response = course.clinic.client.get(
        f"{API_PREFIX}/exports/{path}", params=params, headers=course.clinic.headers("admin")
    )
    assert response.status_code == 200, response.text
    return list(csv.reader(io.StringIO(response.text, newline="")))


def export(course: MeasuredCourse, **params: str) -> list[dict[str, str]]:
    header, *rows = get_csv(course, "redcap.csv", diagnosis=course.patient.diagnosis, **params)
    return [dict(zip(header, row, strict=True)) for row in rows]


def test_one_row_per_record_and_visit_event_with_both_legs(
    measured_course: MeasuredCourse,
) -> None:
    course = measured_course
    header, *_ = get_csv(course, "redcap.csv", diagnosis=course.patient.diagnosis)
    assert header[:2] == ["record_id", "redcap_event_name"]
    rows = export(course)
    assert [(r["record_id"], r["redcap_event_name"]) for r in rows] == [
        (course.patient.study_code, "visit_1_arm_1"),
        (course.patient.study_code, "visit_2_arm_1"),
    ]
    assert [float(r["days_since_baseline"]) for r in rows] == [0.0, 14.0]
    for row in rows:
        assert (row["left_affected"], row["right_affected"]) == ("1", "0")
        assert 5 < float(row["left_mu_kpa"]) < 12 and 11 < float(row["right_mu_kpa"]) < 17
        assert float(row["left_mu_low_kpa"]) < float(row["left_mu_kpa"])
        assert row["visit_date"] == ""  # no dates unless asked for shifted ones
        assert course.patient.name not in row.values()
    assert float(rows[1]["left_mu_kpa"]) > float(rows[0]["left_mu_kpa"])  # 7 → 9 kPa


def test_the_dictionary_is_redcaps_layout_and_names_every_column(
    measured_course: MeasuredCourse,
) -> None:
    course = measured_course
    header, *fields = get_csv(course, "redcap-data-dictionary.csv")
    assert header == REDCAP_DICTIONARY
    assert all(len(field) == len(REDCAP_DICTIONARY) for field in fields)
    names = [field[0] for field in fields]
    data_header = get_csv(course, "redcap.csv", diagnosis=course.patient.diagnosis)[0]
    # redcap_event_name is REDCap's own column, never in a dictionary.
    assert names == [name for name in data_header if name != "redcap_event_name"]
    assert names[0] == "record_id"
    assert {field[1] for field in fields} == {"chamber_test"}
    assert {field[3] for field in fields} <= {"text", "notes", "dropdown", "yesno"}
    by_name = {field[0]: field for field in fields}
    assert by_name["visit_date"][7] == "date_ymd" and by_name["visit_date"][10] == "y"
    # Every dropdown value exported is one of its choices.
    rows = export(course)
    for name, field in by_name.items():
        if field[3] == "dropdown":
            codes = {choice.split(",")[0].strip() for choice in field[5].split("|")}
            assert {row[name] for row in rows} - {""} <= codes, name


def test_date_shifted_export_keeps_intervals_and_the_same_shift(
    measured_course: MeasuredCourse,
) -> None:
    course = measured_course
    first = export(course, dates="date-shifted")
    again = export(course, dates="date-shifted")
    days = [date.fromisoformat(row["visit_date"]) for row in first]
    assert [row["visit_date"] for row in again] == [row["visit_date"] for row in first]
    assert (days[1] - days[0]).days == 14
    shift = (VISIT_DAYS[0] - days[0]).days
    assert 0 <= shift <= 364
    secret = course.clinic.settings.secret_key.get_secret_value()
    assert shift == date_shift_days(course.patient.id, secret)
    assert {date_shift_days(patient_id, secret) for patient_id in range(1, 200)} > {shift}

    with session_factory(course.clinic.settings.database_url)() as session:
        details = session.scalars(
            select(AuditEvent.detail).where(
                AuditEvent.action == "export", AuditEvent.entity_type == "cohort"
            )
        ).all()
    assert sum("redcap.csv dates=date-shifted" in (d or "") for d in details) == 2
