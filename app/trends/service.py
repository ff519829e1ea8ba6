"""A patient's trend: μ and k per visit and limb, against the baseline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.analysis.headline import headline_fields, interval
from app.analysis.models import AnalysisRun, RunStatus
from app.audit.service import record_event
from app.core.errors import PermissionDeniedError
from app.patients.models import AffectedSide, Patient
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.simulations.models import SimulationRun
from app.simulations.service import latest_succeeded_calibrations
from app.trends.schemas import CalibratedPoint, LimbPoint, LimbRatio, TrendRead, TrendVisit
from app.users.models import User
from app.visits.models import Visit
from app.visits.schemas import Treatment

SECONDS_PER_DAY = 86400.0


@dataclass(frozen=True)
class Measurement:
    """The headline numbers of one limb at one visit."""

    visit_id: int
    recording_id: int
    run_id: int
    limb: str
    affected: bool
    mu_kpa: float | None
    mu_ci95_kpa: tuple[float, float] | None
    k_m2: float | None
    k_ci95_m2: tuple[float, float] | None
    k_status: str | None
    calibrated: CalibratedPoint | None = None


@dataclass(frozen=True)
class OrderedMeasurement(Measurement):
    """A measurement with the place of its visit in the patient's time order."""

    visit_order: int = 0


def calibrated_point(row) -> CalibratedPoint | None:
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


def patient_measurements(session: Session, patient_id: int) -> list[Measurement]:
    """Every limb measurement of the patient: per recording its newest succeeded run, and
    within a visit the newest recording of each limb; each with its run's latest
    succeeded calibration, if any."""
    calibrations = latest_succeeded_calibrations().subquery()
    rows = session.execute(
        select(
            Recording.visit_id,
            Recording.id.label("recording_id"),
            AnalysisRun.id.label("run_id"),
            Recording.limb,
            Recording.affected,
            AnalysisRun.mu_kpa,
            AnalysisRun.mu_ci95_low_kpa,
            AnalysisRun.mu_ci95_high_kpa,
            AnalysisRun.k_m2,
            AnalysisRun.k_ci95_low_m2,
            AnalysisRun.k_ci95_high_m2,
            AnalysisRun.k_status,
            *CALIBRATION_COLUMNS,
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .join(AnalysisRun, AnalysisRun.recording_id == Recording.id)
        .outerjoin(calibrations, calibrations.c.analysis_run_id == AnalysisRun.id)
        .outerjoin(SimulationRun, SimulationRun.id == calibrations.c.simulation_run_id)
        .where(Visit.patient_id == patient_id, AnalysisRun.status == RunStatus.SUCCEEDED.value)
        .order_by(Recording.id, AnalysisRun.id)
    ).all()
    # Later rows overwrite earlier ones: the newest run, then the newest recording, wins.
    by_visit_limb = {
        (row.visit_id, row.limb): Measurement(
            visit_id=row.visit_id,
            recording_id=row.recording_id,
            run_id=row.run_id,
            limb=row.limb,
            affected=row.affected,
            **headline_fields(row),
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
    return LimbRatio(
        mu_ratio=ratio(affected[0].mu_kpa, unaffected[0].mu_kpa),
        k_ratio=ratio(affected[0].k_m2, unaffected[0].k_m2),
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


def patient_trend(*, session: Session, patient_id: int, user: User) -> TrendRead:
    """The patient's trend; the view is audited."""
    patient = get_patient(session=session, patient_id=patient_id, user=user)
    visits = list(
        session.scalars(
            select(Visit).where(Visit.patient_id == patient.id).order_by(Visit.visit_at, Visit.id)
        )
    )
    trend = build_trend(
        patient_id=patient.id,
        study_code=patient.study_code,
        visits=visits,
        measurements=patient_measurements(session, patient.id),
    )
    record_event(
        session,
        actor=user,
        action="view",
        entity_type="trend",
        entity_id=patient.id,
        patient_id=patient.id,
    )
    session.commit()
    return trend


@dataclass(frozen=True)
class CourseSummary:
    """What the patient list shows of one patient: the last visit and the affected limb's
    baseline and latest measurement (each limb's baseline is its earliest measured visit)."""

    last_visit_at: datetime | None
    last_visit_utc_offset_min: int | None
    limb: str | None
    baseline: Measurement | None
    latest: Measurement | None


def _newest_succeeded_runs(patient_ids: list[int]):
    """Per recording of these patients, the id of its newest succeeded run.

    Grouped over the page's own recordings only: a correlated subquery per row made
    PostgreSQL hash the whole analysis_run table on every page (LATERAL would do, but
    SQLite has none).
    """
    return (
        select(AnalysisRun.recording_id, func.max(AnalysisRun.id).label("run_id"))
        .join(Recording, Recording.id == AnalysisRun.recording_id)
        .join(Visit, Visit.id == Recording.visit_id)
        .where(Visit.patient_id.in_(patient_ids), AnalysisRun.status == RunStatus.SUCCEEDED.value)
        .group_by(AnalysisRun.recording_id)
        .subquery("newest")
    )


def _summary_limb(side: str, by_limb: dict[str, list[Measurement]]) -> str | None:
    """The named affected side; for both legs, the limb measured most recently."""
    if side in (AffectedSide.LEFT, AffectedSide.RIGHT):
        return side if side in by_limb else None
    return max(
        by_limb, key=lambda limb: (by_limb[limb][-1].visit_order, limb == "left"), default=None
    )


def course_summaries(
    *, session: Session, patients: Sequence[Patient], user: User
) -> dict[int, CourseSummary]:
    """For a page of patients, in one query: last visit, and the affected limb's course.

    Not audited itself: it shows the patients of a list whose view the caller audits.
    """
    if not user.is_clinical:
        raise PermissionDeniedError("measurements are shown to clinicians and therapists only")
    if not patients:
        return {}
    patient_ids = [patient.id for patient in patients]
    newest = _newest_succeeded_runs(patient_ids)
    rows = session.execute(
        select(
            Visit.patient_id,
            Visit.id.label("visit_id"),
            Visit.visit_at,
            Visit.visit_utc_offset_min,
            Recording.id.label("recording_id"),
            Recording.limb,
            Recording.affected,
            AnalysisRun.id.label("run_id"),
            AnalysisRun.mu_kpa,
            AnalysisRun.mu_ci95_low_kpa,
            AnalysisRun.mu_ci95_high_kpa,
            AnalysisRun.k_m2,
            AnalysisRun.k_ci95_low_m2,
            AnalysisRun.k_ci95_high_m2,
            AnalysisRun.k_status,
        )
        .select_from(Visit)
        .outerjoin(Recording, (Recording.visit_id == Visit.id) & Recording.affected.is_(True))
        .outerjoin(newest, newest.c.recording_id == Recording.id)
        .outerjoin(AnalysisRun, AnalysisRun.id == newest.c.run_id)
        .where(Visit.patient_id.in_(patient_ids))
        .order_by(Visit.patient_id, Visit.visit_at, Visit.id, Recording.id)
    ).all()
    last_visit: dict[int, tuple[datetime, int]] = {}
    # (patient, visit, limb) → measurement; a later recording of the same limb replaces it.
    measured: dict[tuple[int, int, str], OrderedMeasurement] = {}
    visit_order: dict[int, int] = {}
    for row in rows:
        last_visit[row.patient_id] = (row.visit_at, row.visit_utc_offset_min)
        order = visit_order.setdefault(row.visit_id, len(visit_order))
        if row.run_id is None:
            continue
        measured[(row.patient_id, row.visit_id, row.limb)] = OrderedMeasurement(
            visit_order=order,
            visit_id=row.visit_id,
            recording_id=row.recording_id,
            run_id=row.run_id,
            limb=row.limb,
            affected=row.affected,
            **headline_fields(row),
        )
    courses: dict[int, dict[str, list[Measurement]]] = {}
    for (patient_id, _, limb), measurement in measured.items():
        courses.setdefault(patient_id, {}).setdefault(limb, []).append(measurement)
    summaries = {}
    for patient in patients:
        by_limb = courses.get(patient.id, {})
        for course in by_limb.values():
            course.sort(key=lambda m: m.visit_order)
        limb = _summary_limb(patient.affected_side, by_limb)
        visited = last_visit.get(patient.id)
        summaries[patient.id] = CourseSummary(
            last_visit_at=visited[0] if visited else None,
            last_visit_utc_offset_min=visited[1] if visited else None,
            limb=limb,
            baseline=by_limb[limb][0] if limb else None,
            latest=by_limb[limb][-1] if limb else None,
        )
    return summaries
