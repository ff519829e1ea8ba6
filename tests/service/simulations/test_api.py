"""The simulation API: clinicians request, clinical roles read, every view audited; a run
that has not succeeded is refused with the reason. Needs the dispatcher (the embedded mode
runs simulations on a thread of their own)."""

from __future__ import annotations

from sqlalchemy import select, update

from app.analysis.models import AnalysisRun
from app.audit.models import AuditEvent
from app.jobs.dispatcher import app_dispatcher
from app.main import API_PREFIX
from app.simulations.models import SimulationRun
from tests.service.simulations.conftest import SimulationClinic

ABSENT_ID = 2_147_483_000
CHECK = {"kind": "check", "skin_modulus_mpa": 0.25, "mesh": "coarse"}


def post(analysed: SimulationClinic, body: dict, role: str = "clinician", run_id=None):
    clinic = analysed.clinic
    return clinic.client.post(
        f"{API_PREFIX}/analysis-runs/{run_id or analysed.analysis['id']}/simulations",
        json=body,
        headers=clinic.headers(role),
    )


def get(analysed: SimulationClinic, path: str, role: str = "clinician"):
    return analysed.clinic.client.get(API_PREFIX + path, headers=analysed.clinic.headers(role))


def audit_rows(analysed: SimulationClinic, role: str, action: str) -> list[AuditEvent]:
    with analysed.context.sessions() as session:
        query = select(AuditEvent).where(
            AuditEvent.actor_id == analysed.clinic.accounts[role].user.id,
            AuditEvent.action == action,
            AuditEvent.entity_type == "simulation_run",
        )
        return list(session.scalars(query))


def test_a_clinician_requests_a_check_and_every_clinical_role_reads_it(analysed):
    accepted = post(analysed, CHECK)
    assert accepted.status_code == 202, accepted.text
    row = accepted.json()
    assert (row["analysis_run_id"], row["kind"]) == (analysed.analysis["id"], "check")
    assert row["status"] in {"queued", "running", "succeeded"}
    assert audit_rows(analysed, "clinician", "create")

    app_dispatcher(analysed.clinic.client.app).wait_idle()
    done = get(analysed, f"/simulation-runs/{row['id']}", role="therapist")
    assert done.status_code == 200, done.text
    body = done.json()
    assert body["status"] == "succeeded", body["error"]
    assert body["parameters"]["skin_modulus_mpa"] == 0.25
    assert body["parameters"]["mesh"] == "coarse"
    assert body["rmse_mm"] == body["result"]["check"]["rmse_mm"]
    assert audit_rows(analysed, "therapist", "view")

    listed = get(analysed, f"/analysis-runs/{analysed.analysis['id']}/simulations")
    assert [item["id"] for item in listed.json()] == [row["id"]]
    assert "result" not in listed.json()[0]  # the list carries the headline only


def test_only_clinicians_request_and_admins_read_nothing(analysed):
    assert post(analysed, CHECK, role="therapist").status_code == 403
    assert post(analysed, CHECK, role="admin").status_code == 403
    listed = get(analysed, f"/analysis-runs/{analysed.analysis['id']}/simulations", "admin")
    assert listed.status_code == 403


def test_an_analysis_that_has_not_succeeded_is_refused_with_the_reason(analysed):
    with analysed.context.sessions() as session:
        session.execute(
            update(AnalysisRun)
            .where(AnalysisRun.id == analysed.analysis["id"])
            .values(status="failed")
        )
        session.commit()
    refused = post(analysed, CHECK)
    assert refused.status_code == 409
    assert "is failed: only a succeeded analysis can be checked" in refused.json()["detail"]


def test_bad_requests_are_refused_clearly(analysed):
    negative = post(analysed, CHECK | {"skin_modulus_mpa": -1})
    assert negative.status_code == 422
    assert "skin_modulus_mpa" in negative.text
    assert post(analysed, CHECK | {"kind": "guess"}).status_code == 422
    assert post(analysed, CHECK, run_id=ABSENT_ID).status_code == 404
    assert get(analysed, f"/simulation-runs/{ABSENT_ID}").status_code == 404


def test_a_user_gets_429_beyond_their_quota_of_unfinished_simulations(
    analysed: SimulationClinic,
):
    quota = analysed.clinic.settings.simulations_per_user
    accepted = [post(analysed, CHECK) for _ in range(quota)]
    assert [answer.status_code for answer in accepted] == [202] * quota, accepted[0].text
    ids = [answer.json()["id"] for answer in accepted]
    analysed.set_status(SimulationRun, ids, "queued")  # as if none had finished yet

    refused = post(analysed, CHECK)
    assert refused.status_code == 429, refused.text
    assert f"at most {quota} at a time" in refused.json()["detail"]
    assert post(analysed, CHECK, role="admin").status_code != 429  # another user's quota

    analysed.set_status(SimulationRun, ids[:1], "failed")
    assert post(analysed, CHECK).status_code == 202  # one finished: room for one more
