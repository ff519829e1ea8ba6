"""The simulation a site asks for after every succeeded analysis (setting
``auto_simulation``: "off", "check" or "calibration")."""

from __future__ import annotations

import logging

from sqlalchemy.orm import Session, sessionmaker

from app.core.errors import DomainError
from app.simulations.models import SimulationKind
from app.simulations.parameters import SimulationParameters
from app.simulations.service import create_simulation

log = logging.getLogger(__name__)


def queue_automatic_simulation(
    sessions: sessionmaker[Session], analysis_run_id: int, mode: str
) -> int | None:
    """A new queued simulation of the analysis run, of the kind ``mode`` names; None when the
    mode is "off" or the run gives the simulator nothing to work on (the reason is logged)."""
    if mode == "off":
        return None
    parameters = SimulationParameters(kind=SimulationKind(mode))
    with sessions() as session:
        try:
            row = create_simulation(
                session=session, analysis_run_id=analysis_run_id, parameters=parameters, user=None
            )
        except DomainError as error:
            log.info("no automatic %s of analysis run %s: %s", mode, analysis_run_id, error)
            return None
        return row.id
