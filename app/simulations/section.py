"""The simulations section of the analysis page: the newest simulation (its progress bar while
it runs, its reason if it failed), the newest succeeded one in full, and the history."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun
from app.analysis.result import StoredAnalysis
from app.core.units import PA_PER_MPA
from app.identity.models import User
from app.jobs.models import RunStatus
from app.simulations import presentation
from app.simulations.charts import comparison_figure
from app.simulations.fit_words import shown_check
from app.simulations.models import SimulationRun
from app.simulations.parameters import DEFAULT_SKIN
from app.simulations.result import StoredSimulation
from app.simulations.service import simulations_of_analysis_run
from app.web.charts import figure_json

CHART_TITLE = "Measured and simulated circumference change at the gauge"
PENDING = frozenset({RunStatus.QUEUED.value, RunStatus.RUNNING.value, RunStatus.FAILED.value})


def status_url(simulation_id: int) -> str:
    return f"/simulations/{simulation_id}/status"


def _shown(rows: list[SimulationRun], simulation_id: int | None) -> SimulationRun | None:
    """The simulation asked for, else the newest succeeded one."""
    for row in rows:
        if row.id == simulation_id or (
            simulation_id is None and row.status == RunStatus.SUCCEEDED.value
        ):
            return row
    return None


def _latest_calibration(rows: list[SimulationRun]) -> SimulationRun | None:
    return next(
        (r for r in rows if r.status == RunStatus.SUCCEEDED.value and r.kind == "calibration"),
        None,
    )


def simulation_section(
    *, session: Session, user: User, run: AnalysisRun, simulation_id: int | None = None
) -> dict[str, Any]:
    """The page's context for the simulations of ``run`` (the list view is audited)."""
    if run.status != RunStatus.SUCCEEDED.value:
        return {"simulations_possible": False}
    rows = simulations_of_analysis_run(session=session, analysis_run_id=run.id, user=user)
    shown = _shown(rows, simulation_id)
    newest = rows[0] if rows else None
    pending = newest if newest is not None and newest.status in PENDING else None
    calibration = _latest_calibration(rows)
    figure = None
    stored = StoredSimulation.read(shown.result) if shown is not None else None
    analysed = StoredAnalysis.read(run.result)
    if stored is not None and stored.check.series is not None:
        holds = analysed.cycles if analysed is not None else []
        figure = figure_json(comparison_figure(stored.check.series, holds, title=CHART_TITLE))
    return {
        "simulations_possible": True,
        "simulation": shown,
        "simulation_kind": presentation.KIND_WORDS.get(shown.kind) if shown else None,
        "simulation_inputs": presentation.model_words(shown) if shown else None,
        "simulation_holds": presentation.hold_rows(shown) if shown else [],
        "simulation_figure": figure,
        "model_check": shown_check(stored, analysed) if stored is not None else None,
        "physics_warnings": presentation.physics_warnings(shown) if shown else [],
        "pending_step": presentation.progress_step(pending) if pending else None,
        "calibration": calibration,
        "calibrated": presentation.calibrated(calibration) if calibration else None,
        "pending_simulation": pending,
        "pending_status_url": status_url(pending.id) if pending else None,
        "simulation_history": presentation.history_rows(rows),
        "skin_default_mpa": DEFAULT_SKIN.youngs_modulus_pa / PA_PER_MPA,
        "k_for_check": run.k_m2 is not None,
    }
