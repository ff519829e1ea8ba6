"""The job and the sweeper: redelivery is harmless, failures are recorded, no run is lost."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import update

from app.analysis import service as runs
from app.analysis.job import ANALYSIS_JOB, analyse_run
from app.analysis.models import AnalysisRun
from app.core.db import session_factory, utcnow
from app.jobs.dispatcher import app_dispatcher
from app.jobs.lifecycle import MAX_ATTEMPTS
from app.jobs.sweeper import sweep, sweep_kind
from app.main import API_PREFIX
from tests.service.clinic import Clinic


@pytest.fixture
def finished(sqlite_clinic: Clinic, fast_csv: bytes) -> dict:
    accepted = sqlite_clinic.upload(fast_csv).json()
    return sqlite_clinic.wait_for_run(accepted["analysis_run_id"])


def set_run(clinic: Clinic, run_id: int, **values) -> None:
    with session_factory(clinic.settings.database_url)() as session:
        session.execute(update(AnalysisRun).where(AnalysisRun.id == run_id).values(**values))
        session.commit()


def test_a_second_delivery_of_a_finished_run_changes_nothing(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    assert analyse_run(finished["id"], context) is None
    assert sqlite_clinic.run(finished["id"]) == finished


def test_a_stuck_run_is_requeued_and_finishes_once(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    # As a worker killed mid-job leaves it: running, result not yet written.
    set_run(
        sqlite_clinic, finished["id"], status="running", result=None,
        started_at=utcnow() - timedelta(hours=1),
    )  # fmt: skip
    sent: list[int] = []

    report = sweep_kind(
        ANALYSIS_JOB,
        context.sessions,
        lambda ids: sent.extend(ids) or ids,
        stuck_after=timedelta(minutes=10),
        dispatch_grace=timedelta(seconds=0),
    )

    assert report.requeued == (finished["id"],)
    assert sent == [finished["id"]]
    assert analyse_run(finished["id"], context) == "succeeded"
    assert analyse_run(finished["id"], context) is None  # the sweeper's duplicate send
    again = sqlite_clinic.run(finished["id"])
    assert again["status"] == "succeeded"
    assert again["attempts"] == 2
    assert again["result"] == finished["result"]


def test_a_recent_running_run_is_left_alone(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    set_run(sqlite_clinic, finished["id"], status="running", started_at=utcnow())
    report = sweep_kind(
        ANALYSIS_JOB, context.sessions, lambda ids: ids,
        stuck_after=timedelta(minutes=10), dispatch_grace=timedelta(seconds=0),
    )  # fmt: skip
    assert report == type(report)(requeued=(), dispatched=())
    assert sqlite_clinic.run(finished["id"])["status"] == "running"


def test_a_run_never_handed_to_a_queue_is_sent_by_the_sweeper(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    set_run(
        sqlite_clinic, finished["id"], status="queued", dispatched_at=None,
        created_at=utcnow() - timedelta(minutes=1),
    )  # fmt: skip
    report = sweep_kind(
        ANALYSIS_JOB, context.sessions, lambda ids: ids,
        stuck_after=timedelta(minutes=10), dispatch_grace=timedelta(seconds=10),
    )  # fmt: skip
    assert report.dispatched == (finished["id"],)


def test_a_replaced_attempt_cannot_overwrite_the_run(sqlite_clinic: Clinic, finished):
    sessions = app_dispatcher(sqlite_clinic.client.app).context.sessions
    set_run(sqlite_clinic, finished["id"], status="queued")
    with sessions() as session:
        stale = runs.LIFECYCLE.claim(session, finished["id"])
        later = utcnow() + timedelta(minutes=1)  # the stale attempt's lease has run out
        runs.LIFECYCLE.requeue_stuck(session, running_since_before=later, now=later)
        current = runs.LIFECYCLE.claim(session, finished["id"])
        assert current == stale + 1
        assert not runs.LIFECYCLE.fail(
            session, finished["id"], stale, "late answer", estimator_version="x"
        )
        assert runs.record_success(session, finished["id"], current, finished["result"])
    run = sqlite_clinic.run(finished["id"])
    assert run["status"] == "succeeded"
    assert run["error"] is None


def test_a_missing_raw_file_fails_the_run_with_the_reason(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    for path in (sqlite_clinic.settings.data_dir / "raw").iterdir():
        path.unlink()
    set_run(sqlite_clinic, finished["id"], status="queued")
    assert analyse_run(finished["id"], context) == "failed"
    run = sqlite_clinic.run(finished["id"])
    assert run["status"] == "failed"
    assert "missing" in run["error"]


def test_a_run_interrupted_too_often_is_failed_not_requeued(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    set_run(
        sqlite_clinic, finished["id"], status="running", attempts=MAX_ATTEMPTS,
        started_at=utcnow() - timedelta(hours=1),
    )  # fmt: skip
    report = sweep_kind(
        ANALYSIS_JOB, context.sessions, lambda ids: ids,
        stuck_after=timedelta(minutes=10), dispatch_grace=timedelta(seconds=0),
    )  # fmt: skip
    assert report.requeued == ()
    run = sqlite_clinic.run(finished["id"])
    assert run["status"] == "failed"
    assert "interrupted" in run["error"]


def recording_answer(clinic: Clinic, run: dict) -> int:
    url = f"{API_PREFIX}/recordings/{run['recording_id']}"
    return clinic.client.get(url, headers=clinic.headers()).status_code


@pytest.mark.parametrize("record", ["visit", "patient"])
def test_deleting_a_visit_or_patient_removes_its_raw_files_at_once(
    sqlite_clinic: Clinic, finished, record: str
):
    raw = sqlite_clinic.settings.data_dir / "raw"
    assert len(list(raw.iterdir())) == 1
    record_id = sqlite_clinic.visit.id if record == "visit" else sqlite_clinic.patient.id
    response = sqlite_clinic.client.delete(
        f"{API_PREFIX}/{record}s/{record_id}", headers=sqlite_clinic.headers("admin")
    )
    assert response.status_code == 204, response.text
    assert list(raw.iterdir()) == []
    assert recording_answer(sqlite_clinic, finished) == 404


def test_the_sweeper_removes_only_files_that_no_recording_names(sqlite_clinic: Clinic, finished):
    context = app_dispatcher(sqlite_clinic.client.app).context
    stray = context.store.save(b"left by a crash between commit and file deletion")
    report = sweep(
        [ANALYSIS_JOB], context.sessions, lambda kind, ids: ids, store=context.store,
        stuck_after=lambda kind: timedelta(minutes=10), dispatch_grace=timedelta(seconds=0),
        orphan_grace=timedelta(0),
    )  # fmt: skip
    assert report.removed_files == 1
    assert not context.store.path_for(stray.storage_key).exists()
    raw = sqlite_clinic.client.get(
        f"{API_PREFIX}/recordings/{finished['recording_id']}/raw", headers=sqlite_clinic.headers()
    )
    assert raw.status_code == 200


def test_a_fresh_unreferenced_file_is_kept_as_a_possible_upload_in_progress(
    sqlite_clinic: Clinic, finished
):
    context = app_dispatcher(sqlite_clinic.client.app).context
    fresh = context.store.save(b"written, its row not yet committed")
    report = sweep(
        [ANALYSIS_JOB], context.sessions, lambda kind, ids: ids, store=context.store,
        stuck_after=lambda kind: timedelta(minutes=10), dispatch_grace=timedelta(seconds=0),
    )  # fmt: skip
    assert report.removed_files == 0
    assert context.store.path_for(fresh.storage_key).exists()
