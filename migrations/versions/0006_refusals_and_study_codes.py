"""Refused requests are an audited action, and study codes are unique regardless of case.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

OLD_ACTIONS = (
    "view", "create", "update", "delete", "export", "login", "logout", "login_failed", "download"
)  # fmt: skip
NEW_ACTIONS = (*OLD_ACTIONS, "refused")
APPEND_ONLY_MESSAGE = "audit_event is append-only"
# A rebuilt SQLite table loses its triggers: they are made again (as in 0001).
SQLITE_APPEND_ONLY = tuple(
    f"""
    CREATE TRIGGER audit_event_no_{verb.lower()} BEFORE {verb} ON audit_event
    BEGIN SELECT RAISE(ABORT, '{APPEND_ONLY_MESSAGE}'); END
    """
    for verb in ("UPDATE", "DELETE")
)
STUDY_CODE_INDEX = "uq_patient_study_code_lower"


def _values(actions: Sequence[str]) -> str:
    return "action IN (" + ", ".join(f"'{action}'" for action in actions) + ")"


def _set_actions(actions: Sequence[str]) -> None:
    if op.get_bind().dialect.name == "sqlite":
        with op.batch_alter_table("audit_event", recreate="always") as batch:
            batch.drop_constraint(op.f("ck_audit_event_action"), type_="check")
            batch.create_check_constraint("action", _values(actions))
        for statement in SQLITE_APPEND_ONLY:
            op.execute(statement)
        return
    op.drop_constraint(op.f("ck_audit_event_action"), "audit_event", type_="check")
    op.create_check_constraint("action", "audit_event", _values(actions))


def refuse_case_duplicates() -> None:
    """Name the codes that would clash, rather than fail on the index with a driver error."""
    clashes = op.get_bind().execute(
        sa.text(
            "SELECT lower(study_code) FROM patient GROUP BY lower(study_code) "
            "HAVING count(*) > 1 ORDER BY 1"
        )
    )
    codes = list(clashes.scalars())
    if codes:
        raise RuntimeError(
            "study codes that differ only in case must be renamed before this migration: "
            + ", ".join(codes)
        )


def upgrade() -> None:
    _set_actions(NEW_ACTIONS)
    refuse_case_duplicates()
    op.create_index(STUDY_CODE_INDEX, "patient", [sa.text("lower(study_code)")], unique=True)


def downgrade() -> None:
    op.drop_index(STUDY_CODE_INDEX, "patient")
    refused = op.get_bind().scalar(
        sa.text("SELECT count(*) FROM audit_event WHERE action = 'refused'")
    )
    if not refused:  # audit rows cannot be removed: with refusals recorded the wider check stays
        _set_actions(OLD_ACTIONS)
