"""A clinic with one short analysed recording, and simulation rows made on it.

The recording is one 50-mmHg hold of a minute at 20 Hz, so that the analysis takes
milliseconds and a re-simulation on the coarse mesh with the linear model about a
second; a calibration (finite model, coarse mesh) takes several seconds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import pytest
from sqlalchemy import update

from app.analysis.models import AnalysisRun
from app.core.db import session_factory
from app.jobs.dispatcher import app_dispatcher
from app.jobs.kind import JobContext
from app.planning.models import TreatmentPlan
from app.simulations import service as simulations
from app.simulations.models import SimulationKind, SimulationRun
from app.simulations.parameters import SimulationParameters
from estimator.synthetic import DemoParameters
from tests.service.clinic import Clinic, recording_csv

SHORT_RECORDING = DemoParameters(
    pressures_mmhg=(50.0,), hold_s=60.0, pause_s=20.0, lead_s=60.0, sampling_hz=20.0, spikes=0
)  # a 60-s lead-in: the estimator measures the gauge's drift there before it reads any creep
CHEAP_CHECK = SimulationParameters(kind=SimulationKind.CHECK, model="linear", mesh="coarse")
CHEAP_CALIBRATION = SimulationParameters(kind=SimulationKind.CALIBRATION, mesh="coarse")


# A tissue so soft that the finite-strain solve at 50 mmHg needs its steps cut.
SOFT_RECORDING = dataclasses.replace(SHORT_RECORDING, shear_modulus_kpa=1.0)


@dataclass
class SimulationClinic:
    clinic: Clinic
    analysis: dict

    @property
    def context(self) -> JobContext:
        return app_dispatcher(self.clinic.client.app).context

    def new_simulation(self, parameters: SimulationParameters = CHEAP_CHECK) -> int:
        with self.context.sessions() as session:
            row = simulations.create_simulation(
                session=session,
                analysis_run_id=self.analysis["id"],
                parameters=parameters,
                user=None,
            )
            return row.id

    def set_status(
        self, model: type[SimulationRun | TreatmentPlan], ids: list[int], status: str
    ) -> None:
        """Write ``status`` on the job rows ``ids`` of ``model`` directly (a quota test's
        "as if none had finished yet")."""
        with self.context.sessions() as session:
            session.execute(update(model).where(model.id.in_(ids)).values(status=status))
            session.commit()

    def simulation(self, simulation_id: int) -> SimulationRun:
        with self.context.sessions() as session:
            row = session.get(SimulationRun, simulation_id)
            session.expunge_all()
            return row

    def analysis_row(self) -> AnalysisRun:
        with session_factory(self.clinic.settings.database_url)() as session:
            row = session.get(AnalysisRun, self.analysis["id"])
            session.expunge_all()
            return row


def analyse(clinic: Clinic, params: DemoParameters = SHORT_RECORDING) -> dict:
    """Upload a synthetic recording and wait for its analysis; the succeeded run."""
    accepted = clinic.upload(recording_csv(params))
    assert accepted.status_code == 202, accepted.text
    analysis = clinic.wait_for_run(accepted.json()["analysis_run_id"])
    assert analysis["status"] == "succeeded", analysis["error"]
    return analysis


@pytest.fixture
def make_analysed(
    sqlite_url: str, make_clinic: Callable[..., Clinic]
) -> Callable[[DemoParameters], SimulationClinic]:
    def make(params: DemoParameters = SHORT_RECORDING) -> SimulationClinic:
        clinic = make_clinic(sqlite_url)
        return SimulationClinic(clinic=clinic, analysis=analyse(clinic, params))

    return make


@pytest.fixture
def analysed(make_analysed: Callable[[DemoParameters], SimulationClinic]) -> SimulationClinic:
    return make_analysed(SHORT_RECORDING)
