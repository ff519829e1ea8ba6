"""A patient's trend: μ and k per visit and limb, against the baseline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from functools import cache
from typing import Any

from sqlalchemy import Row, Select, bindparam, func, or_, select
from sqlalchemy.orm import Session

from app.analysis.headline import RunHeadline, headline_values, interval
from app.analysis.models import AnalysisRun
from app.analysis.reported import (
    REPORTED_CHOICE,
    current_choice,
    reported_headline_columns,
    reported_run_id,
    reported_source,
)
from app.audit.service import record_event
from app.core.db import among_bound_ids, bound_ids
from app.core.errors import PermissionDeniedError
from app.core.units import SECONDS_PER_DAY
from app.identity.models import User
from app.patients.models import AffectedSide, Patient
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.simulations.models import SimulationRun
from app.simulations.service import latest_succeeded_calibrations
from app.trends.schemas import CalibratedPoint, LimbPoint, LimbRatio, TrendRead, TrendVisit
from app.trends.significance import ratio_interval
from app.visits.models import Visit
from app.visits.schemas import Treatment
from app.visits.service import visits_of


class Measurement(RunHeadline):
    """The headline numbers of one limb at one visit: its recording's reported values,
    standard or calibrated (``source``)."""

    visit_id: int
    recording_id: int
    run_id: int
    limb: str
    affected: bool
    source: str = "standard"
    calibrated: CalibratedPoint | None = None


class OrderedMeasurement(Measurement):
    """A measurement with the place of its visit in the patient's time order."""

    visit_order: int = 0


def calibrated_point(row: Row[*tuple[Any, ...]]) -> CalibratedPoint | None:
    """The calibration columns of a row selected with ``CALIBRATION_COLUMNS``."""
    if row.simulation_run_id is None:
        return None
    return CalibratedPoint(
        simulation_run_id=row.simulation_run_id,
        mu_kpa=row.mu_calibrated_kpa,
        mu_ci95_kpa=interval(row.mu_calibrated_ci95_low_kpa, row.mu_calibrated_ci95_high_kpa),
        k_m2=row.k_calibrated_m2,
        k_ci95_m2=interval(row.k_calibrated_ci95_low_m2, row.k_calibrated_ci95_high_m2),
        m=row.m_calibrated,
    )


CALIBRATION_COLUMNS = (
    SimulationRun.id.label("simulation_run_id"),
    SimulationRun.mu_calibrated_kpa,
    SimulationRun.mu_calibrated_ci95_low_kpa,
    SimulationRun.mu_calibrated_ci95_high_kpa,
    SimulationRun.k_calibrated_m2,
    SimulationRun.k_calibrated_ci95_low_m2,
    SimulationRun.k_calibrated_ci95_high_m2,
    SimulationRun.m_calibrated,
)


def _measurements_of_a_patient() -> Select[*tuple[Any, ...]]:
    calibrations = latest_succeeded_calibrations().subquery()
    return (
        select(
            Recording.visit_id,
            Recording.id.label("recording_id"),
            AnalysisRun.id.label("run_id"),
            Recording.limb,
            Recording.affected,
            *reported_headline_columns(AnalysisRun.__table__),
            reported_source(),
            *CALIBRATION_COLUMNS,
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .join(AnalysisRun, AnalysisRun.id == reported_run_id(Recording.id))
        .outerjoin(REPORTED_CHOICE, current_choice(Recording.id))
        .outerjoin(calibrations, calibrations.c.analysis_run_id == AnalysisRun.id)
        .outerjoin(SimulationRun, SimulationRun.id == calibrations.c.simulation_run_id)
        .where(Visit.patient_id == bindparam("patient_id"))
        .order_by(Recording.id)
    )


# Built once, with the patient as a parameter: building it took a third of the trend's time.
MEASUREMENTS_OF_A_PATIENT = _measurements_of_a_patient()


def _measured(row: Row[Any]) -> dict[str, Any]:
    """A measurement's fields read from a row of the measurement queries."""
    return {
        "visit_id": row.visit_id,
        "recording_id": row.recording_id,
        "run_id": row.run_id,
        "limb": row.limb,
        "affected": row.affected,
        **headline_values(row),
        "source": row.reported_source,
    }


def patient_measurements(session: Session, patient_id: int) -> list[Measurement]:
    """Every limb measurement of the patient: per recording its reported run, and within
    a visit the newest recording of each limb; each with its run's latest succeeded
    calibration, if any."""
    rows = session.execute(MEASUREMENTS_OF_A_PATIENT, {"patient_id": patient_id}).all()
    # Later rows overwrite earlier ones: within a visit, the newest recording of a limb wins.
    by_visit_limb = {
        (row.visit_id, row.limb): Measurement(**_measured(row), calibrated=calibrated_point(row))
        for row in rows
    }
    return list(by_visit_limb.values())


def change(value: float | None, baseline: float | None) -> tuple[float | None, float | None]:
    """Absolute and percentage change from the baseline (None where either is missing)."""
    if value is None or baseline is None:
        return None, None
    percent = None if baseline == 0 else 100.0 * (value - baseline) / baseline
    return value - baseline, percent


def ratio(numerator: float | None, denominator: float | None) -> float | None:
    if numerator is None or denominator is None or denominator == 0:
        return None
    return numerator / denominator


def limb_ratio(points: Sequence[LimbPoint]) -> LimbRatio | None:
    """Affected over unaffected, when the visit measured one of each."""
    affected = [p for p in points if p.affected]
    unaffected = [p for p in points if not p.affected]
    if len(affected) != 1 or len(unaffected) != 1:
        return None
    a, u = affected[0], unaffected[0]
    return LimbRatio(
        mu_ratio=ratio(a.mu_kpa, u.mu_kpa),
        mu_ratio_ci95=(
            None
            if a.mu_kpa is None or u.mu_kpa is None
            else ratio_interval(a.mu_kpa, a.mu_ci95_kpa, u.mu_kpa, u.mu_ci95_kpa)
        ),
        k_ratio=ratio(a.k_m2, u.k_m2),
        k_ratio_ci95=(
            None
            if a.k_m2 is None or u.k_m2 is None
            else ratio_interval(a.k_m2, a.k_ci95_m2, u.k_m2, u.k_ci95_m2)
        ),
    )


def build_trend(
    *,
    patient_id: int,
    study_code: str,
    visits: Sequence[Visit],
    measurements: Sequence[Measurement],
) -> TrendRead:
    """Assemble the trend from visits in time order and their limb measurements."""
    if not visits:
        return TrendRead(
            patient_id=patient_id, study_code=study_code, baseline_visit_id=None, visits=[]
        )
    order = {visit.id: index for index, visit in enumerate(visits)}
    ordered = sorted(measurements, key=lambda m: order[m.visit_id])
    limb_baseline: dict[str, Measurement] = {}
    points: dict[int, list[LimbPoint]] = {visit.id: [] for visit in visits}
    for measurement in ordered:
        base = limb_baseline.setdefault(measurement.limb, measurement)
        mu_change, mu_pct = change(measurement.mu_kpa, base.mu_kpa)
        k_change, k_pct = change(measurement.k_m2, base.k_m2)
        points[measurement.visit_id].append(
            LimbPoint(
                limb=measurement.limb,
                affected=measurement.affected,
                recording_id=measurement.recording_id,
                analysis_run_id=measurement.run_id,
                mu_kpa=measurement.mu_kpa,
                mu_ci95_kpa=measurement.mu_ci95_kpa,
                k_m2=measurement.k_m2,
                k_ci95_m2=measurement.k_ci95_m2,
                k_status=measurement.k_status,
                source=measurement.source,
                mu_change_kpa=mu_change,
                mu_change_pct=mu_pct,
                k_change_m2=k_change,
                k_change_pct=k_pct,
                calibrated=measurement.calibrated,
            )
        )
    first = visits[0].visit_at
    return TrendRead(
        patient_id=patient_id,
        study_code=study_code,
        baseline_visit_id=visits[0].id,
        visits=[
            TrendVisit(
                visit_id=visit.id,
                visit_at=visit.visit_at,
                visit_utc_offset_min=visit.visit_utc_offset_min,
                days_since_baseline=(visit.visit_at - first).total_seconds() / SECONDS_PER_DAY,
                treatment=Treatment.model_validate(visit, from_attributes=True),
                limbs=points[visit.id],
                affected_to_unaffected=limb_ratio(points[visit.id]),
            )
            for visit in visits
        ],
    )


def trend_of(*, session: Session, patient: Patient, visits: Sequence[Visit]) -> TrendRead:
    """The trend of ``patient`` over ``visits`` (all of them, in time order); not audited."""
    return build_trend(
        patient_id=patient.id,
        study_code=patient.study_code,
        visits=visits,
        measurements=patient_measurements(session, patient.id),
    )


def audit_trend_view(*, session: Session, user: User, patient_id: int) -> None:
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="trend",
        entity_id=patient_id,
        patient_id=patient_id,
    )


def patient_trend(*, session: Session, patient_id: int, user: User) -> TrendRead:
    """The patient's trend; the view is audited."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    visits, _ = visits_of(session=session, patient_id=patient.id)
    trend = trend_of(session=session, patient=patient, visits=visits)
    audit_trend_view(session=session, user=user, patient_id=patient.id)
    session.commit()
    return trend


@dataclass(frozen=True)
class CourseSummary:
    """What the patient list shows of one patient: the last visit and the affected limb's
    baseline and latest measurement (each limb's baseline is its earliest measured visit)."""

    last_visit_at: datetime | None
    last_visit_utc_offset_min: int | None
    limb: str | None
    baseline: OrderedMeasurement | None
    latest: OrderedMeasurement | None


def _summary_limb(side: str, by_limb: dict[str, list[OrderedMeasurement]]) -> str | None:
    """The named affected side; for both legs, the limb measured most recently."""
    if side in (AffectedSide.LEFT, AffectedSide.RIGHT):
        return side if side in by_limb else None
    return max(
        by_limb, key=lambda limb: (by_limb[limb][-1].visit_order, limb == "left"), default=None
    )


PATIENT_IDS = "patient_ids"


def _last_visits(dialect_name: str) -> Select[*tuple[Any, ...]]:
    """Each patient's last visit (time, then id), one row per patient of ``PATIENT_IDS``."""
    newest = func.row_number().over(
        partition_by=Visit.patient_id, order_by=(Visit.visit_at.desc(), Visit.id.desc())
    )
    ranked = (
        select(Visit.patient_id, Visit.visit_at, Visit.visit_utc_offset_min, newest.label("newest"))
        .where(among_bound_ids(dialect_name, Visit.patient_id, PATIENT_IDS))
        .subquery("ranked_visit")
    )
    return select(ranked.c.patient_id, ranked.c.visit_at, ranked.c.visit_utc_offset_min).where(
        ranked.c.newest == 1
    )


def _course_ends(dialect_name: str) -> Select[*tuple[Any, ...]]:
    """Per patient of ``PATIENT_IDS`` and affected limb, the first and the last measured
    visit's measurement, chosen by the database (at most two rows per limb, whatever the
    number of visits).

    A visit's measurement of a limb is its newest affected recording whose reported run
    succeeded, as the trend takes it. The reported run is a column of the recordings
    (its subquery runs once per recording), and the run's row is joined by its key only
    for the rows kept: a join on the subquery ran it for every pair the join tried.
    """
    measured = (
        select(
            Visit.patient_id,
            Visit.visit_at,
            Recording.visit_id,
            Recording.id.label("recording_id"),
            Recording.limb,
            Recording.affected,
            reported_run_id(Recording.id).label("run_id"),
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .where(
            among_bound_ids(dialect_name, Visit.patient_id, PATIENT_IDS),
            Recording.affected.is_(True),
        )
        .subquery("measured")
    )
    newest = func.row_number().over(
        partition_by=(measured.c.visit_id, measured.c.limb), order_by=measured.c.recording_id.desc()
    )
    per_visit = (
        select(measured, newest.label("newest"))
        .where(measured.c.run_id.is_not(None))
        .subquery("per_visit")
    )
    in_time = (per_visit.c.visit_at, per_visit.c.visit_id)
    limb = (per_visit.c.patient_id, per_visit.c.limb)
    ends = (
        select(
            per_visit,
            func.row_number().over(partition_by=limb, order_by=in_time).label("from_first"),
            func.row_number()
            .over(partition_by=limb, order_by=tuple(column.desc() for column in in_time))
            .label("from_last"),
            func.dense_rank()
            .over(partition_by=per_visit.c.patient_id, order_by=in_time)
            .label("visit_order"),
        )
        .where(per_visit.c.newest == 1)
        .subquery("course_end")
    )
    return (
        select(
            ends.c.patient_id,
            ends.c.visit_id,
            ends.c.recording_id,
            ends.c.limb,
            ends.c.affected,
            ends.c.run_id,
            ends.c.visit_order,
            *reported_headline_columns(AnalysisRun.__table__),
            reported_source(),
        )
        .join(AnalysisRun, AnalysisRun.id == ends.c.run_id)
        .outerjoin(REPORTED_CHOICE, current_choice(ends.c.recording_id))
        .where(or_(ends.c.from_first == 1, ends.c.from_last == 1))
        .order_by(ends.c.patient_id, ends.c.limb, ends.c.visit_order)
    )


@cache
def _summary_statements(dialect_name: str) -> tuple[Select[*tuple[Any, ...]], ...]:
    """Built once per dialect: building them took longer than running them."""
    return _last_visits(dialect_name), _course_ends(dialect_name)


def course_summaries(
    *, session: Session, patients: Sequence[Patient], user: User
) -> dict[int, CourseSummary]:
    """For a page of patients: last visit, and the affected limb's baseline and latest.

    Two queries, both chosen in the database with window functions (PostgreSQL and
    SQLite alike): each patient's last visit, and each affected limb's first and last
    measurement (``_course_ends``), so that a page of 50 patients fetches about 50 and
    200 rows rather than every visit, recording and run of their courses.
    Not audited itself: it shows the patients of a list whose view the caller audits.
    """
    if not user.is_clinical:
        raise PermissionDeniedError("measurements are shown to clinicians and therapists only")
    if not patients:
        return {}
    dialect_name = session.get_bind().dialect.name
    last_visits, course_ends = _summary_statements(dialect_name)
    ids = {PATIENT_IDS: bound_ids(dialect_name, [patient.id for patient in patients])}
    last_visit = {row.patient_id: row for row in session.execute(last_visits, ids)}
    by_patient: dict[int, dict[str, list[OrderedMeasurement]]] = {}
    for row in session.execute(course_ends, ids):
        measurement = OrderedMeasurement(visit_order=row.visit_order, **_measured(row))
        # In time order: the first and the last (one row where the limb was measured once).
        by_patient.setdefault(row.patient_id, {}).setdefault(row.limb, []).append(measurement)
    summaries = {}
    for patient in patients:
        by_limb = {
            limb: [ends[0], ends[-1]] for limb, ends in by_patient.get(patient.id, {}).items()
        }
        limb = _summary_limb(patient.affected_side, by_limb)
        visited = last_visit.get(patient.id)
        summaries[patient.id] = CourseSummary(
            last_visit_at=visited.visit_at if visited else None,
            last_visit_utc_offset_min=visited.visit_utc_offset_min if visited else None,
            limb=limb,
            baseline=by_limb[limb][0] if limb else None,
            latest=by_limb[limb][-1] if limb else None,
        )
    return summaries
