"""A patient's trend: μ and k per visit and limb, against the baseline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Row, Select, bindparam, select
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
from app.core.db import among_ids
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


def patient_measurements(session: Session, patient_id: int) -> list[Measurement]:
    """Every limb measurement of the patient: per recording its reported run, and within
    a visit the newest recording of each limb; each with its run's latest succeeded
    calibration, if any."""
    rows = session.execute(MEASUREMENTS_OF_A_PATIENT, {"patient_id": patient_id}).all()
    # Later rows overwrite earlier ones: within a visit, the newest recording of a limb wins.
    by_visit_limb = {
        (row.visit_id, row.limb): Measurement(
            visit_id=row.visit_id,
            recording_id=row.recording_id,
            run_id=row.run_id,
            limb=row.limb,
            affected=row.affected,
            **headline_values(row),
            source=row.reported_source,
            calibrated=calibrated_point(row),
        )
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


def course_summaries(
    *, session: Session, patients: Sequence[Patient], user: User
) -> dict[int, CourseSummary]:
    """For a page of patients: last visit, and the affected limb's baseline and latest.

    Three single-table queries, each narrowed by the ids the one before found (visits
    of the page's patients, their affected-limb recordings, those recordings' reported
    runs): a join of the three made PostgreSQL's planner scan whole tables.
    Not audited itself: it shows the patients of a list whose view the caller audits.
    """
    if not user.is_clinical:
        raise PermissionDeniedError("measurements are shown to clinicians and therapists only")
    if not patients:
        return {}
    visits = session.execute(
        select(Visit.id, Visit.patient_id, Visit.visit_at, Visit.visit_utc_offset_min)
        .where(among_ids(session, Visit.patient_id, [patient.id for patient in patients]))
        .order_by(Visit.patient_id, Visit.visit_at, Visit.id)
    ).all()
    visit_order = {visit.id: order for order, visit in enumerate(visits)}
    patient_of = {visit.id: visit.patient_id for visit in visits}
    last_visit = {visit.patient_id: visit for visit in visits}
    recordings = session.execute(
        select(Recording.id, Recording.visit_id, Recording.limb, Recording.affected)
        .where(among_ids(session, Recording.visit_id, visit_order), Recording.affected.is_(True))
        .order_by(Recording.id)
    ).all()
    runs = session.execute(
        select(
            AnalysisRun.id,
            AnalysisRun.recording_id,
            *reported_headline_columns(AnalysisRun.__table__),
            reported_source(),
        )
        .outerjoin(REPORTED_CHOICE, current_choice(AnalysisRun.recording_id))
        .where(
            among_ids(
                session, AnalysisRun.recording_id, [recording.id for recording in recordings]
            ),
            AnalysisRun.id == reported_run_id(AnalysisRun.recording_id),
        )
    ).all()
    reported = {run.recording_id: run for run in runs}
    # (visit, limb) → its newest measured recording; a later recording replaces an earlier one.
    measured = {
        (recording.visit_id, recording.limb): recording
        for recording in recordings
        if recording.id in reported
    }
    courses: dict[int, dict[str, list[Row[*tuple[Any, ...]]]]] = {}
    for (visit_id, limb), recording in sorted(
        measured.items(), key=lambda item: visit_order[item[0][0]]
    ):
        courses.setdefault(patient_of[visit_id], {}).setdefault(limb, []).append(recording)

    def measurement(recording: Row[*tuple[Any, ...]]) -> OrderedMeasurement:
        run = reported[recording.id]
        return OrderedMeasurement(
            visit_order=visit_order[recording.visit_id],
            visit_id=recording.visit_id,
            recording_id=recording.id,
            run_id=run.id,
            limb=recording.limb,
            affected=recording.affected,
            **headline_values(run),
            source=run.reported_source,
        )

    summaries = {}
    for patient in patients:
        by_limb = {
            limb: [measurement(course[0]), measurement(course[-1])]
            for limb, course in courses.get(patient.id, {}).items()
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
