"""A simulation row moves queued → running → succeeded | failed exactly once per attempt."""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import update

from app.core.db import utcnow
from app.jobs.lifecycle import MAX_ATTEMPTS
from app.jobs.sweeper import sweep_kind
from app.simulations import service as simulations
from app.simulations.job import SIMULATION_JOB
from app.simulations.models import SimulationRun
from tests.service.simulations.conftest import SimulationClinic

LIFECYCLE = simulations.LIFECYCLE
RESULT = {"simulator_version": "test", "kind": "check", "check": {"rmse_mm": 0.5}}


def test_a_second_claim_is_a_no_op(analysed: SimulationClinic) -> None:
    simulation_id = analysed.new_simulation()
    with analysed.context.sessions() as session:
        assert LIFECYCLE.claim(session, simulation_id) == 1
        assert LIFECYCLE.claim(session, simulation_id) is None
    row = analysed.simulation(simulation_id)
    assert (row.status, row.attempts) == ("running", 1)
    assert row.started_at is not None


def test_a_lost_attempt_cannot_write(analysed: SimulationClinic) -> None:
    simulation_id = analysed.new_simulation()
    with analysed.context.sessions() as session:
        first = LIFECYCLE.claim(session, simulation_id)
        # The sweeper gave the row to a second attempt after the first worker was lost.
        assert LIFECYCLE.release(session, simulation_id, first)
        second = LIFECYCLE.claim(session, simulation_id)
        assert second == first + 1
        assert not LIFECYCLE.progress(session, simulation_id, first, 0.5)
        assert not simulations.record_success(session, simulation_id, first, RESULT)
        assert not LIFECYCLE.fail(session, simulation_id, first, "late", simulator_version="x")
        assert LIFECYCLE.progress(session, simulation_id, second, 0.25)
        assert simulations.record_success(session, simulation_id, second, RESULT)
    row = analysed.simulation(simulation_id)
    assert (row.status, row.progress, row.rmse_mm, row.error) == ("succeeded", 1.0, 0.5, None)


def test_a_stuck_simulation_is_requeued_then_given_up(analysed: SimulationClinic) -> None:
    simulation_id = analysed.new_simulation()
    long_ago = utcnow() - timedelta(hours=2)
    with analysed.context.sessions() as session:
        LIFECYCLE.claim(session, simulation_id)
        session.execute(
            update(SimulationRun)
            .where(SimulationRun.id == simulation_id)
            .values(started_at=long_ago, created_at=long_ago, lease_expires_at=long_ago)
        )
        session.commit()
    sent: list[int] = []
    swept = sweep_kind(
        SIMULATION_JOB,
        analysed.context.sessions,
        lambda ids: sent.extend(ids) or ids,
        stuck_after=timedelta(minutes=30),
        dispatch_grace=timedelta(seconds=0),
    )
    requeued, dispatched = list(swept.requeued), list(swept.dispatched)
    assert requeued == [simulation_id]
    assert dispatched == sent == [simulation_id]
    assert analysed.simulation(simulation_id).status == "queued"

    with analysed.context.sessions() as session:
        LIFECYCLE.claim(session, simulation_id)
        session.execute(
            update(SimulationRun)
            .where(SimulationRun.id == simulation_id)
            .values(started_at=long_ago, attempts=MAX_ATTEMPTS, lease_expires_at=long_ago)
        )
        session.commit()
        assert LIFECYCLE.requeue_stuck(session, running_since_before=utcnow()) == []
    row = analysed.simulation(simulation_id)
    assert row.status == "failed"
    assert f"interrupted {MAX_ATTEMPTS} times" in row.error
