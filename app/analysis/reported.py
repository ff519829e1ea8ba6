"""Which values stand for a recording: the values the patient list, the trend, the visit
page, the report and every export report for it.

A recording reports exactly one run. Until a clinician chooses otherwise that is the
upload's analysis (the recording's first run); a re-analysis or a calibration becomes the
reported value only through a choice (``reported_choice``, newest row wins), and
choosing the upload's run again changes it back. A choice names an analysis run and,
for a calibrated value, the calibration of that run whose μ and k are reported.

Everything that reports a recording's numbers selects the run through
``reported_run_id`` and its numbers through ``reported_headline_columns`` (joined with
``REPORTED_CHOICE`` on ``current_choice``), so that this is decided here and nowhere else.

The functions are correlated scalar subqueries: for each recording of the enclosing
query, one backward probe of the index on (recording_id, id) of the choices and of the
runs, so the cost grows with the recordings shown, not with every run ever made. Where
the query selects runs, compare with the run's own ``recording_id`` (``AnalysisRun.id ==
reported_run_id(AnalysisRun.recording_id)``): as a join condition against the recording
the subquery ran for every pair the join tried, and the cohort export of 20,000 runs took
13 times as long.
"""

from __future__ import annotations

from sqlalchemy import (
    ColumnElement,
    ColumnExpressionArgument,
    FromClause,
    ScalarSelect,
    and_,
    case,
    func,
    literal,
    select,
)
from sqlalchemy.orm import aliased

from app.analysis.headline import HEADLINE_COLUMNS
from app.analysis.models import AnalysisRun, ReportedChoice, ReportedSource
from app.jobs.models import RunStatus

# The rows searched, under names of their own: the enclosing query may select them too.
CANDIDATE = aliased(AnalysisRun, name="candidate_run")
CANDIDATE_CHOICE = aliased(ReportedChoice, name="candidate_choice")
# The recording's current choice, for the enclosing query to outer-join on ``current_choice``.
REPORTED_CHOICE = aliased(ReportedChoice, name="reported_choice")


def _newest_run_id(
    recording_id: ColumnExpressionArgument[int], *, succeeded_only: bool
) -> ScalarSelect[int]:
    query = select(func.max(CANDIDATE.id)).where(CANDIDATE.recording_id == recording_id)
    if succeeded_only:
        query = query.where(CANDIDATE.status == RunStatus.SUCCEEDED.value)
    return query.correlate_except(CANDIDATE).scalar_subquery()


def current_choice_id(recording_id: ColumnExpressionArgument[int]) -> ScalarSelect[int]:
    """The id of the recording's newest choice, or NULL while no clinician has chosen."""
    return (
        select(func.max(CANDIDATE_CHOICE.id))
        .where(CANDIDATE_CHOICE.recording_id == recording_id)
        .correlate_except(CANDIDATE_CHOICE)
        .scalar_subquery()
    )


def current_choice(recording_id: ColumnExpressionArgument[int]) -> ColumnElement[bool]:
    """The condition to outer-join ``REPORTED_CHOICE`` on: the recording's current choice."""
    return REPORTED_CHOICE.id == current_choice_id(recording_id)


def upload_run_id(recording_id: ColumnExpressionArgument[int]) -> ScalarSelect[int]:
    """The id of the recording's first run: the analysis queued with its upload."""
    return (
        select(func.min(CANDIDATE.id))
        .where(CANDIDATE.recording_id == recording_id)
        .correlate_except(CANDIDATE)
        .scalar_subquery()
    )


def chosen_run_id(recording_id: ColumnExpressionArgument[int]) -> ColumnElement[int]:
    """The id of the run reported for the recording, in whatever state it is."""
    chosen = (
        select(CANDIDATE_CHOICE.analysis_run_id)
        .where(CANDIDATE_CHOICE.id == current_choice_id(recording_id))
        .correlate_except(CANDIDATE_CHOICE)
        .scalar_subquery()
    )
    return func.coalesce(chosen, upload_run_id(recording_id))


def reported_run_id(recording_id: ColumnExpressionArgument[int]) -> ScalarSelect[int]:
    """The id of the run reported for the recording that ``recording_id`` names (the
    clinician's choice, else the upload's analysis), or NULL while that run has not
    succeeded."""
    return (
        select(CANDIDATE.id)
        .where(
            CANDIDATE.id == chosen_run_id(recording_id),
            CANDIDATE.status == RunStatus.SUCCEEDED.value,
        )
        .correlate_except(CANDIDATE)
        .scalar_subquery()
    )


def latest_run_id(recording_id: ColumnExpressionArgument[int]) -> ScalarSelect[int]:
    """The id of the recording's newest run in any state: what its progress shows."""
    return _newest_run_id(recording_id, succeeded_only=False)


def is_calibrated() -> ColumnElement[bool]:
    return REPORTED_CHOICE.source == ReportedSource.CALIBRATED.value


def reported_source() -> ColumnElement[str]:
    """'calibrated' or 'standard', of the reported run joined with ``REPORTED_CHOICE``."""
    return case(
        (is_calibrated(), literal(ReportedSource.CALIBRATED.value)),
        else_=literal(ReportedSource.STANDARD.value),
    ).label("reported_source")


def reported_headline_columns(run: FromClause) -> list[ColumnElement[object]]:
    """The reported numbers, named as ``HEADLINE_COLUMNS``: the choice's calibrated values
    where it chose a calibration, else those of ``run`` (the reported run, or an alias of
    its table), for a query that outer-joined ``REPORTED_CHOICE`` on ``current_choice``."""
    return [
        case(
            (is_calibrated(), getattr(REPORTED_CHOICE, column.key)), else_=run.c[column.key]
        ).label(column.key)
        for column in HEADLINE_COLUMNS
    ]


def reported_simulation_id(run_id: ColumnExpressionArgument[int]) -> ColumnElement[int]:
    """The calibration whose values are reported, where the query's run (``run_id``) is the
    one the joined ``REPORTED_CHOICE`` chose; NULL otherwise."""
    return case(
        (
            and_(is_calibrated(), REPORTED_CHOICE.analysis_run_id == run_id),
            REPORTED_CHOICE.simulation_run_id,
        )
    )


def reported_source_of_run(run: FromClause) -> ColumnElement[str]:
    """'standard' or 'calibrated' where ``run`` is the recording's reported run, else NULL
    (an export of every run also carries runs that are not reported)."""
    return case(
        (run.c.id != reported_run_id(run.c.recording_id), None),
        (is_calibrated(), literal(ReportedSource.CALIBRATED.value)),
        else_=literal(ReportedSource.STANDARD.value),
    )
