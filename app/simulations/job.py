"""The simulation job: a re-simulation or calibration of one succeeded analysis run.

It first reproduces the analysis it checks from the stored raw file and parameters and
refuses to go on if the numbers differ; the analysis run itself is only read.
``compute`` is the plain job function that the runner calls between the claim and the
write of the result.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.analysis.job import reanalyse, run_and_recording
from app.analysis.models import AnalysisRun
from app.core.config import Settings
from app.identity.models import User
from app.jobs.dispatcher import Dispatcher
from app.jobs.kind import JobContext, JobKind, Progress, TimeLimits
from app.jobs.runner import load_rows, run_claimed
from app.recordings.models import Recording
from app.recordings.storage import StoredFileError
from app.simulations import service as simulations
from app.simulations.models import SimulationRun
from app.simulations.outcome import simulation_result
from app.simulations.parameters import WALL_TIME_S, SimulationParameters
from app.simulations.reproduction import NotReproducedError, check_reproduced
from estimator.errors import EstimatorError
from simulator.errors import SimulatorError
from simulator.version import __version__

# A simulation stops itself at its wall-time limit; its task's soft limit adds the
# re-analysis, the set-up and the writes, its hard limit the usual grace.
SIMULATION_OVERHEAD_S = 120


def _rows(session: Session, simulation_id: int) -> tuple[SimulationRun, AnalysisRun, Recording]:
    row = session.get_one(SimulationRun, simulation_id)
    return row, *run_and_recording(session, row.analysis_run_id)


def compute(
    simulation_id: int, context: JobContext, progress: Progress | None = None
) -> dict[str, Any]:
    """The simulator's JSON for the simulation's analysis run, reproduced and checked first."""
    row, run, recording = load_rows(
        context,
        f"loading simulation run {simulation_id}",
        lambda session: _rows(session, simulation_id),
    )
    parameters = SimulationParameters.model_validate(row.parameters)
    reproduced = reanalyse(run, recording, context.store)
    check_reproduced(run, reproduced.analysis)
    return simulation_result(reproduced, parameters, progress)


def simulation_limits(_settings: Settings) -> TimeLimits:
    return TimeLimits.with_grace(int(WALL_TIME_S) + SIMULATION_OVERHEAD_S)


SIMULATION_JOB = JobKind(
    name="simulation",
    noun="simulation run",
    activity="simulating",
    task="simulation.run",
    queue="simulation",  # its long runs get workers of their own
    lifecycle=simulations.LIFECYCLE,
    compute=compute,
    record_success=simulations.record_success,
    final_errors=(SimulatorError, EstimatorError, StoredFileError, NotReproducedError),
    too_long="the simulation took longer than its time limit",
    version={"simulator_version": __version__},
    time_limits=simulation_limits,
)


def simulate_run(simulation_id: int, context: JobContext) -> str | None:
    """Claim, compute and store simulation ``simulation_id``; its final status, or None if
    it was not queued (a second delivery)."""
    return run_claimed(SIMULATION_JOB, simulation_id, context)


def queue_simulation(
    *,
    session: Session,
    dispatcher: Dispatcher,
    analysis_run_id: int,
    parameters: SimulationParameters,
    user: User,
    recording_id: int | None = None,
) -> SimulationRun:
    """A new simulation of the analysis run (``service.create_simulation``: audited,
    committed), handed to the dispatcher; the row as it stands after the hand-over."""
    row = simulations.create_simulation(
        session=session,
        analysis_run_id=analysis_run_id,
        parameters=parameters,
        user=user,
        recording_id=recording_id,
        quota=dispatcher.quota(SIMULATION_JOB),
    )
    dispatcher.dispatch(SIMULATION_JOB, [row.id])
    session.refresh(row)
    return row
