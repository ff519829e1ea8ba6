"""The simulation job: a plain function that Celery and the in-process runner both call.

Like the analysis job it claims its row first, so a second delivery of the same message
does nothing, and it always ends the row as succeeded or failed (or, on an
infrastructure error, hands it back to the queue). It first reproduces the analysis it
checks from the stored raw file and parameters and refuses to go on if the numbers
differ; the analysis run itself is only read.
"""

from __future__ import annotations

from collections.abc import Callable

from app.analysis.models import AnalysisRun
from app.recordings.models import Recording
from app.recordings.storage import StoredFileError
from app.simulations import service as simulations
from app.simulations.models import SimulationRun
from app.simulations.outcome import simulation_result
from app.simulations.parameters import SimulationParameters
from app.simulations.reproduction import NotReproducedError, check_reproduced, reanalyse_stored
from estimator.errors import EstimatorError
from simulator.errors import SimulatorError
from simulator.version import __version__
from worker.jobs import JobContext, JobKind, run_claimed
from worker.jobs import with_database_retries as retried

LIFECYCLE = simulations.LIFECYCLE


def simulate_run(simulation_id: int, context: JobContext) -> str | None:
    """Run the simulation ``simulation_id``; the final status, or None if already claimed."""
    return run_claimed(SIMULATION_JOB, simulation_id, context)


def _load(simulation_id: int, context: JobContext):
    def step() -> tuple[SimulationRun, AnalysisRun, Recording]:
        with context.sessions() as session:
            row = session.get(SimulationRun, simulation_id)
            run = session.get(AnalysisRun, row.analysis_run_id)
            recording = session.get(Recording, run.recording_id)
            session.expunge_all()
        return row, run, recording

    return retried(step, context.retry_delays_s, f"loading simulation run {simulation_id}")


def compute(
    simulation_id: int, context: JobContext, progress: Callable[[float], None] | None = None
) -> dict:
    """The simulator's JSON for the simulation's analysis run, reproduced and checked first."""
    row, run, recording = _load(simulation_id, context)
    parameters = SimulationParameters.model_validate(row.parameters)
    reproduced = reanalyse_stored(run, recording, context.store)
    check_reproduced(run, reproduced.analysis)
    return simulation_result(reproduced, parameters, progress)


SIMULATION_JOB = JobKind(
    noun="simulation run",
    activity="simulating",
    lifecycle=LIFECYCLE,
    compute=compute,
    record_success=simulations.record_success,
    final_errors=(SimulatorError, EstimatorError, StoredFileError, NotReproducedError),
    too_long="the simulation took longer than its time limit",
    version={"simulator_version": __version__},
)
