"""The planning API: clinical roles request plans of up to three regimens on a leg's
tissue values, every staff role reads them, every view is audited, and a regimen outside
a pump's range is refused naming its field. Runs on the embedded dispatcher with the
linear model on the coarse mesh and sessions of a few minutes."""

from __future__ import annotations

import copy

import pytest
from sqlalchemy import select

from app.audit.models import AuditEvent
from app.jobs.dispatcher import app_dispatcher
from app.main import API_PREFIX
from app.planning.models import TreatmentPlan
from tests.service.simulations.conftest import SimulationClinic

REGIMEN = {
    "name": "sequential 60",
    "mode": "sequential",
    "chambers": [{"width_mm": 60, "pressure_mmhg": 60}, {"width_mm": 60, "pressure_mmhg": 50}],
    "inflation_s": 4,
    "hold_s": 10,
    "deflation_s": 4,
    "pause_s": 10,
    "session_min": 2,
}
PLAN = {
    "leg": "left",
    "tissue": "standard",
    "regimens": [REGIMEN, {**REGIMEN, "name": "longer hold", "hold_s": 20}],
    "model": "linear",
    "mesh": "coarse",
}


def post(analysed: SimulationClinic, body: dict, role: str = "clinician"):
    clinic = analysed.clinic
    return clinic.client.post(
        f"{API_PREFIX}/patients/{clinic.patient.id}/plans", json=body, headers=clinic.headers(role)
    )


def get(analysed: SimulationClinic, path: str, role: str = "clinician"):
    return analysed.clinic.client.get(API_PREFIX + path, headers=analysed.clinic.headers(role))


def test_a_plan_is_predicted_on_the_reported_tissue_values_and_read_back(analysed):
    accepted = post(analysed, PLAN)
    assert accepted.status_code == 202, accepted.text
    plan_id = accepted.json()["id"]
    assert accepted.json()["tissue"]["source"] == "standard"
    assert accepted.json()["tissue"]["mu_kpa"] == pytest.approx(analysed.analysis["mu_kpa"])
    app_dispatcher(analysed.clinic.client.app).wait_idle()

    plan = get(analysed, f"/plans/{plan_id}", role="therapist").json()
    assert plan["status"] == "succeeded", plan["error"]
    assert plan["model_version"]
    assert [r["name"] for r in plan["results"]] == ["sequential 60", "longer hold"]
    for result in plan["results"]:
        low, high = result["volume_ml_per_session_range"]
        assert 0 < low <= result["volume_ml_per_session"] <= high
        assert (
            result["cycles_simulated"]
            == result["cycles_in_session"]
            == len(result["volume_ml_per_cycle"])
        )
        assert result["peak_pore_pressure_kpa"] > 0
    shorter, longer = plan["results"]
    assert longer["volume_ml_per_cycle"][0] >= shorter["volume_ml_per_cycle"][0]

    listed = get(analysed, f"/patients/{analysed.clinic.patient.id}/plans", role="admin")
    assert listed.status_code == 200 and [p["id"] for p in listed.json()] == [plan_id]
    with analysed.context.sessions() as session:
        actions = set(
            session.scalars(
                select(AuditEvent.action).where(AuditEvent.entity_type == "treatment_plan")
            )
        )
    assert actions == {"create", "view"}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda r: r["chambers"][0].update(pressure_mmhg=0), "pressure_mmhg"),
        (lambda r: r["chambers"][1].update(pressure_mmhg=201), "pressure_mmhg"),
        (lambda r: r.update(hold_s=0), "hold_s"),
        (lambda r: r.update(pause_s=-1), "pause_s"),
        (lambda r: r.update(chambers=[{"width_mm": 40, "pressure_mmhg": 40}] * 13), "chambers"),
    ],
)
def test_a_regimen_beyond_the_pump_is_refused_naming_the_field(analysed, change, field):
    body = copy.deepcopy(PLAN)
    change(body["regimens"][0])
    refused = post(analysed, body)
    assert refused.status_code == 422
    assert field in refused.text
    listed = get(analysed, f"/patients/{analysed.clinic.patient.id}/plans")
    assert listed.json() == []  # nothing was stored


def test_admins_read_but_do_not_plan_and_a_leg_without_analysis_is_refused(analysed):
    assert post(analysed, PLAN, role="admin").status_code == 403
    refused = post(analysed, {**PLAN, "leg": "right"})
    assert refused.status_code == 422 and "right leg" in refused.text
    refused = post(analysed, {**PLAN, "tissue": "calibrated"})
    assert refused.status_code == 422 and "calibration" in refused.text


def test_plans_and_simulations_share_one_quota_of_the_simulation_workers(analysed):
    clinic = analysed.clinic
    quota = clinic.settings.simulations_per_user
    accepted = [post(analysed, PLAN) for _ in range(quota)]
    assert [a.status_code for a in accepted] == [202] * quota, accepted[0].text
    ids = [a.json()["id"] for a in accepted]
    app_dispatcher(clinic.client.app).wait_idle()
    analysed.set_status(TreatmentPlan, ids, "queued")  # as if none had finished yet

    refused = post(analysed, PLAN)
    assert refused.status_code == 429, refused.text
    assert f"at most {quota} at a time" in refused.json()["detail"]
    simulation = clinic.client.post(
        f"{API_PREFIX}/analysis-runs/{analysed.analysis['id']}/simulations",
        json={"kind": "check", "skin_modulus_mpa": 0.25, "mesh": "coarse"},
        headers=clinic.headers("clinician"),
    )
    assert simulation.status_code == 429, simulation.text  # no way around it by simulating
    assert post(analysed, PLAN, role="therapist").status_code == 202  # another user's quota

    analysed.set_status(TreatmentPlan, ids[:1], "failed")
    assert post(analysed, PLAN).status_code == 202  # one finished: room for one more
    with analysed.context.sessions() as session:
        unfinished = session.scalars(
            select(TreatmentPlan.id).where(TreatmentPlan.status.in_(("queued", "running")))
        ).all()
    assert set(ids[1:]) <= set(unfinished)
