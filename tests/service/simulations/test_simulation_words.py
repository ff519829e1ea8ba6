"""The simulations on the analysis page in words: the model check's verdict with its numbers,
the labels of the standard and calibrated k, what dominates each calibrated interval, the
model's physics warnings with their meaning, each run's simulator version and the step a
calibration is at."""

from __future__ import annotations

import re

from hypothesis import given
from hypothesis import strategies as st
from sqlalchemy import update

from app.analysis.result import StoredAnalysis
from app.core.db import session_factory
from app.jobs.dispatcher import app_dispatcher
from app.simulations import service as simulations
from app.simulations.fit_words import VERDICT_WORDS, judged
from app.simulations.job import compute, simulate_run
from app.simulations.models import SimulationRun
from app.simulations.presentation import WARNING_MEANING, WARNING_MEANINGS
from app.simulations.result import StoredSimulation
from app.simulations.steps import CALIBRATION_SHARE, SLOTS, calibration_step
from app.web.numbers import format_number
from estimator.geometry import Geometry
from simulator.calibration import MAX_ITERATIONS, UNCERTAINTY_SIMULATIONS
from simulator.simulation import Scenario
from simulator.stepping import History
from simulator.validity import compaction_warnings
from simulator.version import __version__
from tests.service.simulations import test_simulation_pages as pages
from tests.service.simulations.conftest import CHEAP_CALIBRATION, CHEAP_CHECK
from tests.service.simulations.test_simulation_pages import calibrate, page_of, visible

clinic = pages.clinic  # the pages' fixtures: a clinic, and a short analysed recording
analysed = pages.analysed

STEP = re.compile(r"simulation (\d+) of (\d+): (.*)")


def check(clinic, run) -> int:
    with session_factory(clinic.database_url)() as session:
        row = simulations.create_simulation(
            session=session, analysis_run_id=run["id"], parameters=CHEAP_CHECK, user=None
        )
    assert simulate_run(row.id, app_dispatcher(clinic.client().app).context) == "succeeded"
    return row.id


def stored_row(clinic, simulation_id: int) -> SimulationRun:
    with session_factory(clinic.database_url)() as session:
        row = session.get(SimulationRun, simulation_id)
        session.expunge_all()
        return row


def test_a_check_gives_its_verdict_in_words_with_the_numbers(analysed):
    clinic, run = analysed
    simulation_id = check(clinic, run)
    row = stored_row(clinic, simulation_id)
    found = judged(
        StoredSimulation.model_validate(row.result), StoredAnalysis.model_validate(run["result"])
    )
    text = visible(page_of(clinic, run).text)
    assert f"Model check: {VERDICT_WORDS[found.verdict]}" in text
    assert f"RMSE over the holds {format_number(row.rmse_mm)} mm" in text
    assert f"measurement noise {format_number(found.noise_m * 1e3)} mm" in text
    assert "The numbers of the model check" in text
    assert "u eu" not in text.split("Symbols and equations")[0]
    assert "Fast (undrained) drop, measured (mm)" in text
    assert "Slow (drained) creep, simulated (mm)" in text


def test_each_run_keeps_its_simulator_version(analysed):
    clinic, run = analysed
    older, newer = check(clinic, run), check(clinic, run)
    with session_factory(clinic.database_url)() as session:
        session.execute(
            update(SimulationRun).where(SimulationRun.id == older).values(simulator_version="0.2.0")
        )
        session.commit()
    page = page_of(clinic, run).text
    rows = re.findall(r"<tr[^>]*>\s*<td>.*?Simulation (\d+)</a>.*?</tr>", page, re.S)
    assert sorted(int(r) for r in rows) == sorted([older, newer])
    history = visible(page.split("<h3>Simulations of this analysis</h3>")[1])
    assert "0.2.0" in history and __version__ in history
    shown_older = visible(page_of(clinic, run, simulation=older).text)
    assert "Simulator model version 0.2.0" in shown_older
    shown_newer = visible(page_of(clinic, run, simulation=newer).text)
    assert f"Simulator model version {__version__}" in shown_newer


def test_a_physics_warning_is_shown_with_what_it_means(analysed):
    clinic, run = analysed
    simulation_id = check(clinic, run)
    geometry = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0)
    (warning,) = compaction_warnings(
        History(min_tissue_j=0.7, max_closed_share=0.05), Scenario(geometry=geometry)
    )
    row = stored_row(clinic, simulation_id)
    other = "a warning this page has no words for"
    result = row.result | {"check": row.result["check"] | {"warnings": [warning, other]}}
    with session_factory(clinic.database_url)() as session:
        session.execute(
            update(SimulationRun).where(SimulationRun.id == simulation_id).values(result=result)
        )
        session.commit()
    text = visible(page_of(clinic, run).text)
    assert "The model warns:" in text and warning in text
    assert f"For the result: {WARNING_MEANINGS[0][1]}" in text
    assert f"{other}. For the result: {WARNING_MEANING}" in text


def test_the_calibrated_values_are_labelled_with_what_dominates(analysed):
    clinic, run = analysed
    simulation_id = calibrate(clinic, run)
    calibration = stored_row(clinic, simulation_id).result["calibration"]
    text = visible(page_of(clinic, run).text)
    assert "Calibrated: this model's calibration" in text
    assert "with the paper's M = 0.300" in text
    assert calibration["mu_dominant_text"] in text
    if calibration["k_dominant_text"]:
        assert calibration["k_dominant_text"] in text
    assert "The parts of the calibrated intervals" in text
    for part in calibration["mu_parts_kpa"]:
        assert part["basis"] in text
    assert "E_s not measured: the prior 0.1–1 MPa" in text
    assert f"simulator {__version__}" in text


@given(slot=st.integers(0, SLOTS - 1), within=st.floats(0.0, 0.999))
def test_the_stored_progress_names_the_calibrations_step(slot, within):
    words = calibration_step(CALIBRATION_SHARE * (slot + within) / SLOTS)
    number, total, what = STEP.match(words).groups()
    if slot < MAX_ITERATIONS:
        assert (int(number), int(total)) == (slot + 1, MAX_ITERATIONS)
        assert what.startswith("finding M and μ")
    else:
        assert (int(number), int(total)) == (slot - MAX_ITERATIONS + 1, UNCERTAINTY_SIMULATIONS)
        assert "model uncertainty" in what
    assert calibration_step(CALIBRATION_SHARE).startswith("last simulation")


def test_a_running_calibration_reports_its_steps_in_order(analysed):
    clinic, run = analysed
    with session_factory(clinic.database_url)() as session:
        row = simulations.create_simulation(
            session=session, analysis_run_id=run["id"], parameters=CHEAP_CALIBRATION, user=None
        )
        # claimed at once, as its job would, so that no sweep sends it to a worker meanwhile
        attempt = simulations.LIFECYCLE.claim(session, row.id)
    assert attempt == 1
    fractions: list[float] = []
    compute(row.id, app_dispatcher(clinic.client().app).context, fractions.append)
    steps = [calibration_step(f) for f in fractions]
    iterations = [int(m.group(1)) for s in steps if (m := STEP.match(s)) and "finding" in s]
    assert iterations[0] == 1 and iterations == sorted(iterations)
    assert set(iterations) == set(range(1, max(iterations) + 1))  # one after the other
    assert any("model uncertainty" in s for s in steps)
    assert steps[-1].startswith("last simulation")
    # and the poll answers the step of the stored progress while it runs
    with session_factory(clinic.database_url)() as session:
        assert simulations.LIFECYCLE.progress(
            session, row.id, attempt, CALIBRATION_SHARE * 2.5 / SLOTS
        )
    status = clinic.client("therapist").get(f"/simulations/{row.id}/status").json()
    assert status["step"] == calibration_step(CALIBRATION_SHARE * 2.5 / SLOTS)
    assert status["step"].startswith("simulation 3 of 6")
    text = visible(page_of(clinic, run).text)
    assert f"Simulating: {status['step']}" in text
