"""Analysis-run API: status, progress and result, for clients that poll."""

from __future__ import annotations

from fastapi import APIRouter

from app.analysis import service
from app.analysis.schemas import AnalysisRunRead
from app.auth.deps import ClinicalUser
from app.core.db import SessionDep
from app.core.schemas import EntityId

router = APIRouter(tags=["analysis"])


@router.get("/analysis-runs/{run_id}", response_model=AnalysisRunRead)
def read_analysis_run(run_id: EntityId, user: ClinicalUser, session: SessionDep) -> AnalysisRunRead:
    return AnalysisRunRead.model_validate(
        service.view_run(session=session, run_id=run_id, user=user)
    )
