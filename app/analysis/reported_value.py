"""The values reported for one recording, and the history of the clinicians' choices, as
the recording API and the analysis page show them (which run is reported is decided in
``reported.py``; making a choice is ``app/simulations/reporting.py``)."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analysis.models import AnalysisRun, ReportedChoice, ReportedSource
from app.analysis.schemas import ReportedRead
from app.identity.models import User


def _choices(session: Session, recording_id: int) -> list[tuple[ReportedChoice, str | None]]:
    return [
        (row.ReportedChoice, row.name)
        for row in session.execute(
            select(ReportedChoice, User.name)
            .outerjoin(User, User.id == ReportedChoice.chosen_by_id)
            .where(ReportedChoice.recording_id == recording_id)
            .order_by(ReportedChoice.id.desc())
        )
    ]


def _of_choice(choice: ReportedChoice, run: AnalysisRun, chosen_by: str | None) -> ReportedRead:
    numbers = choice if choice.source == ReportedSource.CALIBRATED.value else run
    return ReportedRead(
        analysis_run_id=choice.analysis_run_id,
        simulation_run_id=choice.simulation_run_id,
        source=ReportedSource(choice.source),
        mu_kpa=numbers.mu_kpa,
        k_m2=numbers.k_m2,
        chosen_by=chosen_by,
        chosen_at=choice.chosen_at,
        reason=choice.reason,
    )


def _of_upload(run: AnalysisRun) -> ReportedRead:
    return ReportedRead(
        analysis_run_id=run.id,
        simulation_run_id=None,
        source=ReportedSource.STANDARD,
        mu_kpa=run.mu_kpa,
        k_m2=run.k_m2,
        chosen_by=None,
        chosen_at=None,
        reason=None,
    )


def reported_history(
    *, session: Session, recording_id: int, runs: list[AnalysisRun]
) -> list[ReportedRead]:
    """Every value the recording has reported, newest (the current one) first, ending with
    its upload's analysis; empty while it has no run. ``runs`` are the recording's runs;
    not audited (the caller's view of the recording is)."""
    if not runs:
        return []
    by_id = {run.id: run for run in runs}
    upload = min(runs, key=lambda run: run.id)
    chosen = [
        _of_choice(choice, by_id[choice.analysis_run_id], name)
        for choice, name in _choices(session, recording_id)
    ]
    return [*chosen, _of_upload(upload)]
