"""A patient's trend: μ and k per visit and limb, against the baseline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, RunStatus
from app.audit.service import record_event
from app.patients.service import get_patient
from app.recordings.models import Recording
from app.trends.schemas import LimbPoint, LimbRatio, TrendRead, TrendVisit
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


def _pair(low: float | None, high: float | None) -> tuple[float, float] | None:
    return None if low is None or high is None else (low, high)


def patient_measurements(session: Session, patient_id: int) -> list[Measurement]:
    """Every limb measurement of the patient: per recording its newest succeeded run, and
    within a visit the newest recording of each limb."""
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
        )
        .join(Visit, Visit.id == Recording.visit_id)
        .join(AnalysisRun, AnalysisRun.recording_id == Recording.id)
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
            mu_kpa=row.mu_kpa,
            mu_ci95_kpa=_pair(row.mu_ci95_low_kpa, row.mu_ci95_high_kpa),
            k_m2=row.k_m2,
            k_ci95_m2=_pair(row.k_ci95_low_m2, row.k_ci95_high_m2),
            k_status=row.k_status,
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
