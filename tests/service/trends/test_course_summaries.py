"""The patient list's course summaries, chosen in the database: the last visit and the
affected limb's first and last measurement, the same on PostgreSQL and SQLite."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
from sqlalchemy import select

from app.core.db import session_factory
from app.identity.models import User
from app.identity.roles import Role
from app.jobs.models import RunStatus
from app.patients.models import Patient
from app.trends.service import CourseSummary, course_summaries
from app.visits.models import Visit
from tests.service.accounts import add_user
from tests.service.records import add_analysed_recording, new_patient, new_visit


def day(month: int, day_of_month: int = 1) -> datetime:
    return datetime(2026, month, day_of_month, 9, 0, tzinfo=UTC)


def measure(
    url: str,
    visit: Visit,
    limb: str,
    mu_kpa: float,
    *,
    affected: bool = True,
    status: str = RunStatus.SUCCEEDED.value,
) -> int:
    recording = add_analysed_recording(
        url, visit, limb=limb, affected=affected, mu_kpa=mu_kpa, k_m2=1e-13, status=status
    )
    return recording.id


def summaries_of(url: str, user: User, patients: list[Patient]) -> dict[int, CourseSummary]:
    with session_factory(url)() as session:
        ids = [patient.id for patient in patients]
        loaded = list(session.scalars(select(Patient).where(Patient.id.in_(ids))))
        by_id = {patient.id: patient for patient in loaded}
        return course_summaries(session=session, patients=[by_id[i] for i in ids], user=user)


@pytest.mark.parametrize("database", ["postgres", "sqlite"])
def test_baseline_latest_and_last_visit_are_those_of_the_course(
    database: str, request: pytest.FixtureRequest
) -> None:
    url = request.getfixturevalue(f"{database}_url")
    author = add_user(url, (Role.CLINICIAN,), label="summaries")
    left = new_patient(url, author, affected_side="left")
    first = new_visit(url, left, author, visit_at=day(1))
    baseline = measure(url, first, "left", 10.0)
    measure(url, first, "right", 14.0, affected=False)  # not the affected limb
    second = new_visit(url, left, author, visit_at=day(2))
    measure(url, second, "left", 11.0)
    measure(url, second, "left", 99.0, status=RunStatus.FAILED.value)  # newer, not measured
    third = new_visit(url, left, author, visit_at=day(3))
    measure(url, third, "left", 12.0)
    latest = measure(url, third, "left", 13.0)  # the newest recording of the visit wins
    fourth = new_visit(url, left, author, visit_at=day(4))  # the last visit, not measured

    both = new_patient(url, author, affected_side="both")
    early = new_visit(url, both, author, visit_at=day(1))
    measure(url, early, "left", 5.0)
    right_baseline = measure(url, early, "right", 6.0)
    late = new_visit(url, both, author, visit_at=day(2))
    right_latest = measure(url, late, "right", 7.0)  # the limb measured most recently

    tied = new_patient(url, author, affected_side="both")
    one = new_visit(url, tied, author, visit_at=day(5))
    measure(url, one, "right", 8.0)
    only = measure(url, one, "left", 9.0)  # both measured last at one visit: the left

    same_time = new_patient(url, author, affected_side="right")
    earlier_id = new_visit(url, same_time, author, visit_at=day(6))
    measure(url, earlier_id, "right", 3.0)
    later_id = new_visit(url, same_time, author, visit_at=day(6))
    tie_latest = measure(url, later_id, "right", 4.0)

    never = new_patient(url, author, affected_side="left")
    unmeasured = new_patient(url, author, affected_side="right")
    new_visit(url, unmeasured, author, visit_at=day(7))
    measure(url, new_visit(url, unmeasured, author, visit_at=day(8)), "left", 2.0)

    patients = [left, both, tied, same_time, never, unmeasured]
    summaries = summaries_of(url, author, patients)

    def ends(patient: Patient) -> tuple[object, ...]:
        summary = summaries[patient.id]
        points = (summary.baseline, summary.latest)
        return (
            summary.limb,
            *((p.recording_id, p.visit_id, p.mu_kpa) if p else None for p in points),
        )

    assert ends(left) == ("left", (baseline, first.id, 10.0), (latest, third.id, 13.0))
    assert summaries[left.id].last_visit_at == fourth.visit_at
    assert summaries[left.id].latest and summaries[left.id].latest.run_id
    assert ends(both) == ("right", (right_baseline, early.id, 6.0), (right_latest, late.id, 7.0))
    assert ends(tied) == ("left", (only, one.id, 9.0), (only, one.id, 9.0))
    assert ends(same_time)[2] == (tie_latest, later_id.id, 4.0)
    assert ends(never) == (None, None, None)
    assert summaries[never.id].last_visit_at is None
    assert ends(unmeasured) == (None, None, None)  # only the other leg measured
    assert summaries[unmeasured.id].last_visit_at == day(8)
