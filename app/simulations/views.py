"""Pages of the simulation domain: the status a simulation's progress bar polls.

A simulation is requested from the analysis page (``app/pages/analysis.py``), through
the same service as the API.
"""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from app.core.deps import SessionDep
from app.core.schemas import EntityId
from app.identity.deps import ClinicalUser
from app.jobs.models import polled_state
from app.simulations import service
from app.simulations.presentation import progress_step

router = APIRouter(include_in_schema=False)


@router.get("/simulations/{simulation_id}/status")
def simulation_status(
    simulation_id: EntityId, user: ClinicalUser, session: SessionDep
) -> JSONResponse:
    """What the progress bar polls: status, progress, error and, while it runs, which
    simulation of the run is at work."""
    row = service.simulation_status(session=session, simulation_id=simulation_id, user=user)
    return JSONResponse(polled_state(row) | {"step": progress_step(row)})
