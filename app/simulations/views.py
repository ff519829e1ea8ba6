"""Pages of the simulation domain: request a check or a calibration from the analysis page,
and the status its progress bar polls.

The request goes through the same service as the API (audited, a new row each time; the
analysis run is only read); a refused request re-renders the analysis page with the reason.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response
from pydantic import ValidationError

from app.analysis.views import analysis_page
from app.auth.deps import ClinicalUser, ClinicianUser
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.core.errors import DomainError, NotFoundError
from app.core.schemas import EntityId
from app.jobs.dispatcher import Dispatcher, request_dispatcher
from app.recordings.views import FormDep
from app.simulations import service
from app.simulations.parameters import SimulationParameters
from app.simulations.presentation import status_json
from app.simulations.schemas import SimulationRequest

router = APIRouter(include_in_schema=False)

DispatcherDep = Annotated[Dispatcher, Depends(request_dispatcher)]
SKIN_SLOT = "skin_modulus_mpa"
REQUEST_SLOT = "request"  # a refusal of the request as a whole (e.g. the run has failed)


def _form_request(form) -> SimulationRequest:
    """The API's request from the form (E_s typed in MPa, a decimal comma accepted)."""
    skin = str(form.get("skin_modulus_mpa") or "").strip().replace(",", ".")
    fields = {"kind": form.get("kind"), "mesh": form.get("mesh") or "default"}
    if skin:
        fields["skin_modulus_mpa"] = skin
    return SimulationRequest(**fields)


def _problem(error: ValidationError) -> tuple[str, str]:
    """(form slot, message) of the first problem: the E_s field's own, or the request's."""
    first = error.errors()[0]
    name = str(first.get("loc", ("",))[-1])
    where = {"skin_modulus_mpa": "skin stiffness E_s", "mesh": "mesh", "kind": "kind"}
    slot = SKIN_SLOT if name == SKIN_SLOT else REQUEST_SLOT
    return slot, f"The {where.get(name, 'request')} is not valid: {first['msg']}."


@router.post("/recordings/{recording_id}/simulations")
def request_simulation(
    request: Request,
    recording_id: EntityId,
    user: ClinicianUser,
    session: SessionDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
    form: FormDep,
) -> Response:
    """A new simulation of the analysis run on show; 303 back to its page."""
    shown = form.get("run")
    run_id = int(shown) if isinstance(shown, str) and shown.isdigit() else None
    errors: dict[str, str] = {}
    if run_id is None:
        raise NotFoundError("no analysis run was named")
    try:
        asked = _form_request(form)
        parameters = SimulationParameters(**asked.model_dump())
        row = service.create_simulation(
            session=session,
            analysis_run_id=run_id,
            parameters=parameters,
            user=user,
            recording_id=recording_id,
        )
    except ValidationError as error:
        slot, message = _problem(error)
        errors[slot] = message
    except DomainError as error:
        if isinstance(error, NotFoundError):
            raise
        errors[REQUEST_SLOT] = error.message
    if errors:
        return analysis_page(
            request,
            session=session,
            user=user,
            recording_id=recording_id,
            run_id=run_id,
            data_dir=settings.data_dir,
            simulation_errors=errors,
            simulation_values={
                name: str(form.get(name) or "") for name in ("skin_modulus_mpa", "mesh")
            },
            status_code=422,
        )
    dispatcher.dispatch_simulations([row.id])
    return RedirectResponse(f"/recordings/{recording_id}?run={run_id}#simulations", status_code=303)


@router.get("/simulations/{simulation_id}/status")
def simulation_status(simulation_id: EntityId, user: ClinicalUser, session: SessionDep):
    """What the progress bar polls: status, progress and error (no clinical numbers, so
    polling writes no audit rows; the page it leads to is audited)."""
    row = service.simulation_status(session=session, simulation_id=simulation_id, user=user)
    return JSONResponse(status_json(row))
