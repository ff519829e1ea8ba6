"""Users, sessions, patients, visits and the append-only audit log.

Revision ID: 0001
Revises:
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

APPEND_ONLY_MESSAGE = "audit_event is append-only"

POSTGRES_APPEND_ONLY = (
    f"""
    CREATE FUNCTION audit_event_append_only() RETURNS trigger LANGUAGE plpgsql AS $$
    BEGIN
        RAISE EXCEPTION '{APPEND_ONLY_MESSAGE}';
    END;
    $$
    """,
    """
    CREATE TRIGGER audit_event_append_only BEFORE UPDATE OR DELETE ON audit_event
    FOR EACH ROW EXECUTE FUNCTION audit_event_append_only()
    """,
)
POSTGRES_DROP_APPEND_ONLY = (
    "DROP TRIGGER IF EXISTS audit_event_append_only ON audit_event",
    "DROP FUNCTION IF EXISTS audit_event_append_only()",
)
SQLITE_APPEND_ONLY = tuple(
    f"""
    CREATE TRIGGER audit_event_no_{verb.lower()} BEFORE {verb} ON audit_event
    BEGIN SELECT RAISE(ABORT, '{APPEND_ONLY_MESSAGE}'); END
    """
    for verb in ("UPDATE", "DELETE")
)
SQLITE_DROP_APPEND_ONLY = tuple(
    f"DROP TRIGGER IF EXISTS audit_event_no_{verb}" for verb in ("update", "delete")
)


def timestamp(name: str, *, nullable: bool = False) -> sa.Column:
    return sa.Column(name, sa.DateTime(timezone=True), nullable=nullable)


def created_by() -> sa.Column:
    return sa.Column("created_by_id", sa.Integer(), sa.ForeignKey("user_account.id"))


def upgrade() -> None:
    op.create_table(
        "user_account",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("email", sa.String(254), nullable=False, unique=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("is_active", sa.Boolean(), nullable=False),
        sa.Column("password_hash", sa.String(255), nullable=False),
        sa.Column("failed_login_count", sa.Integer(), nullable=False),
        timestamp("locked_until", nullable=True),
        timestamp("created_at"),
        timestamp("last_login_at", nullable=True),
    )
    op.create_table(
        "user_role",
        sa.Column(
            "user_id",
            sa.Integer(),
            sa.ForeignKey("user_account.id", ondelete="CASCADE"),
            primary_key=True,
        ),
        sa.Column("role", sa.String(20), primary_key=True),
        sa.CheckConstraint("role IN ('clinician', 'therapist', 'admin')", name="role"),
    )
    op.create_table(
        "user_session",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "user_id",
            sa.Integer(),
            sa.ForeignKey("user_account.id", ondelete="CASCADE"),
            nullable=False,
            index=True,
        ),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        timestamp("created_at"),
        timestamp("last_seen_at"),
        timestamp("expires_at"),
        timestamp("revoked_at", nullable=True),
    )
    op.create_table(
        "patient",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("study_code", sa.String(32), nullable=False, unique=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("date_of_birth", sa.Date()),
        sa.Column("hospital_number", sa.String(64), unique=True),
        sa.Column("sex", sa.String(10), nullable=False),
        sa.Column("diagnosis", sa.String(120), nullable=False, index=True),
        sa.Column("stage", sa.String(3), nullable=False, index=True),
        sa.Column("affected_side", sa.String(5), nullable=False),
        sa.Column("notes", sa.Text()),
        timestamp("created_at"),
        timestamp("updated_at"),
        created_by(),
        sa.CheckConstraint("sex IN ('female', 'male', 'other', 'unknown')", name="sex"),
        sa.CheckConstraint("stage IN ('0', 'I', 'II', 'III')", name="stage"),
        sa.CheckConstraint("affected_side IN ('left', 'right', 'both')", name="affected_side"),
    )
    op.create_table(
        "visit",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "patient_id",
            sa.Integer(),
            sa.ForeignKey("patient.id", ondelete="CASCADE"),
            nullable=False,
        ),
        timestamp("visit_at"),
        sa.Column("visit_utc_offset_min", sa.Integer(), nullable=False),
        sa.Column("ipc_mode", sa.String(40)),
        sa.Column("ipc_chambers", sa.Integer()),
        sa.Column("ipc_pressures_mmhg", sa.JSON()),
        sa.Column("ipc_inflation_s", sa.Double()),
        sa.Column("ipc_hold_s", sa.Double()),
        sa.Column("ipc_deflation_s", sa.Double()),
        sa.Column("ipc_session_min", sa.Double()),
        sa.Column("ipc_sessions_per_day", sa.Integer()),
        sa.Column("bandaging", sa.String(200)),
        sa.Column("stockings", sa.String(200)),
        sa.Column("notes", sa.Text()),
        timestamp("created_at"),
        timestamp("updated_at"),
        created_by(),
        sa.Index("ix_visit_patient_id_visit_at", "patient_id", "visit_at"),
    )
    op.create_table(
        "audit_event",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("occurred_at", sa.DateTime(timezone=True), nullable=False, index=True),
        sa.Column("actor_id", sa.Integer(), sa.ForeignKey("user_account.id")),
        sa.Column("action", sa.String(20), nullable=False),
        sa.Column("entity_type", sa.String(40), nullable=False),
        sa.Column("entity_id", sa.String(64)),
        sa.Column("patient_id", sa.Integer()),
        sa.Column("old", sa.JSON()),
        sa.Column("new", sa.JSON()),
        sa.Column("detail", sa.Text()),
        sa.CheckConstraint(
            "action IN ('view', 'create', 'update', 'delete', 'export', 'login', 'logout', "
            "'login_failed', 'download')",
            name="action",
        ),
        sa.Index("ix_audit_event_patient_id_occurred_at", "patient_id", "occurred_at"),
        sa.Index("ix_audit_event_actor_id_occurred_at", "actor_id", "occurred_at"),
    )
    append_only = {"postgresql": POSTGRES_APPEND_ONLY, "sqlite": SQLITE_APPEND_ONLY}
    for statement in append_only.get(op.get_bind().dialect.name, ()):
        op.execute(statement)


def downgrade() -> None:
    drop_append_only = {"postgresql": POSTGRES_DROP_APPEND_ONLY, "sqlite": SQLITE_DROP_APPEND_ONLY}
    for statement in drop_append_only.get(op.get_bind().dialect.name, ()):
        op.execute(statement)
    for table in ("audit_event", "visit", "patient", "user_session", "user_role", "user_account"):
        op.drop_table(table)
