"""The cohort query and its CSV stream: one row per reported (or, asked for, every succeeded)
analysis run.

Every cell is computed by the database (see columns.py). PostgreSQL writes
the CSV itself (``COPY … TO STDOUT``), which keeps a large export at the
database's pace; elsewhere the rows pass through Python's csv writer as they
are.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session, sessionmaker

from app.analysis.models import AnalysisRun
from app.analysis.reported import (
    REPORTED_CHOICE,
    current_choice,
    reported_run_id,
    reported_simulation_id,
)
from app.audit.service import Actor, record_event
from app.exports.columns import (
    CALIBRATION,
    COLUMNS,
    DICTIONARY_HEADER,
    FIRST_VISIT,
    HEADER,
    LATEST_CALIBRATION,
    RESULTS,
    TEXT_COLUMNS,
    dictionary_rows,
)
from app.jobs.models import RunStatus
from app.patients.models import Patient
from app.recordings.models import Recording
from app.visits.models import Visit

ROWS_PER_CHUNK = 1000
CHUNK_BYTES = 256 * 1024
EXPORT_WORK_MEM = "64MB"


@dataclass(frozen=True)
class CohortFilter:
    """Which runs to export; every field narrows the selection."""

    visit_from: datetime | None = None
    visit_to: datetime | None = None
    diagnosis: str | None = None
    stage: str | None = None
    all_runs: bool = False

    def narrow(self, query: Select[*tuple[Any, ...]]) -> Select[*tuple[Any, ...]]:
        """``query`` (which joins Visit and Patient) kept to the visits and patients asked for."""
        if self.visit_from is not None:
            query = query.where(Visit.visit_at >= self.visit_from)
        if self.visit_to is not None:
            query = query.where(Visit.visit_at <= self.visit_to)
        if self.diagnosis is not None:
            query = query.where(Patient.diagnosis == self.diagnosis)
        if self.stage is not None:
            query = query.where(Patient.stage == self.stage)
        return query


def cohort_query(filters: CohortFilter) -> Select[*tuple[Any, ...]]:
    """The export's rows; the patient's identifying fields are never selected."""
    query: Select[*tuple[Any, ...]] = (
        select(*(column.expression.label(column.name) for column in COLUMNS))
        .select_from(AnalysisRun)
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .join(Visit, Visit.id == Recording.visit_id)
        .join(Patient, Patient.id == Visit.patient_id)
        .join(FIRST_VISIT, FIRST_VISIT.c.patient_id == Patient.id)
        .join(RESULTS, RESULTS.c.run_id == AnalysisRun.id)
        .outerjoin(REPORTED_CHOICE, current_choice(AnalysisRun.recording_id))
        .outerjoin(LATEST_CALIBRATION, LATEST_CALIBRATION.c.analysis_run_id == AnalysisRun.id)
        # The reported calibration where the run reports one, else its latest.
        .outerjoin(
            CALIBRATION,
            CALIBRATION.id
            == func.coalesce(
                reported_simulation_id(AnalysisRun.id), LATEST_CALIBRATION.c.simulation_run_id
            ),
        )
        .where(AnalysisRun.status == RunStatus.SUCCEEDED.value)
    )
    if not filters.all_runs:
        query = query.where(AnalysisRun.id == reported_run_id(AnalysisRun.recording_id))
    return filters.narrow(query).order_by(
        Patient.study_code, Visit.visit_at, Recording.id, AnalysisRun.id
    )


def audit_export(*, session: Session, user: Actor, detail: str) -> None:
    """The export's audit row (what was asked for), committed before a row is sent."""
    record_event(
        session, actor=user, action="export", entity_type="cohort", entity_id=None, detail=detail
    )
    session.commit()


def csv_cell(value: Any) -> str:
    """One cell: text always quoted (so that neither ',' nor ';' splits it), numbers bare,
    None empty; as PostgreSQL's COPY writes them with ``FORCE_QUOTE`` on the text columns."""
    if value is None:
        return ""
    if isinstance(value, str):
        return '"' + value.replace('"', '""') + '"'
    return str(value)


def csv_text(rows: Iterable[Iterable[Any]]) -> Iterator[str]:
    """CSV text in chunks of ``ROWS_PER_CHUNK`` rows."""
    lines: list[str] = []
    for count, row in enumerate(rows, start=1):
        lines.append(",".join(csv_cell(value) for value in row) + "\n")
        if count % ROWS_PER_CHUNK == 0:
            yield "".join(lines)
            lines = []
    yield "".join(lines)


def _postgres_copy(
    session: Session, query: Select[*tuple[Any, ...]], quoted: Sequence[str]
) -> Iterator[bytes]:
    sql = query.compile(session.get_bind(), compile_kwargs={"literal_binds": True})
    driver = session.connection().connection.driver_connection
    if driver is None:
        raise RuntimeError("the database connection was closed before the export")
    cursor = driver.cursor()
    # The rows are sorted whole; let the sort stay in memory rather than spill to disk.
    cursor.execute(f"SET LOCAL work_mem = '{EXPORT_WORK_MEM}'")
    copy_sql = f"COPY ({sql}) TO STDOUT WITH (FORMAT csv, FORCE_QUOTE ({', '.join(quoted)}))"
    with cursor.copy(copy_sql) as copy:
        # COPY hands over about a row at a time; the response gets larger pieces.
        pending: list[bytes] = []
        size = 0
        for data in copy:
            pending.append(bytes(data))
            size += len(data)
            if size >= CHUNK_BYTES:
                # COPY already wrote UTF-8: passed on as bytes, never decoded and re-encoded.
                yield b"".join(pending)
                pending, size = [], 0
        yield b"".join(pending)


def stream_cohort(sessions: sessionmaker[Session], filters: CohortFilter) -> Iterator[str | bytes]:
    """The cohort CSV, read with its own session so that it outlives the request's."""
    yield next(csv_text([HEADER]))
    with sessions() as session:
        yield from query_csv(session, cohort_query(filters), TEXT_COLUMNS)


def query_csv(
    session: Session, query: Select[*tuple[Any, ...]], quoted: Sequence[str]
) -> Iterator[str | bytes]:
    """The query's rows as CSV, the columns named in ``quoted`` (those holding text) quoted."""
    if session.get_bind().dialect.name == "postgresql":
        yield from _postgres_copy(session, query, quoted)
    else:
        rows = session.execute(query, execution_options={"yield_per": ROWS_PER_CHUNK})
        yield from csv_text(rows)


def data_dictionary() -> Iterator[str]:
    return csv_text([DICTIONARY_HEADER, *dictionary_rows()])
