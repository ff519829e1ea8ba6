"""Accounts: temporary passwords, proposed clinical roles, log-in throttling by address.

The lock-out columns go: failures are counted per address and per address and e-mail in
``login_throttle`` (the embedded mode's store; production keeps them in Redis).

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def timestamp(name: str, *, nullable: bool = False) -> sa.Column:
    return sa.Column(name, sa.DateTime(timezone=True), nullable=nullable)


def upgrade() -> None:
    with op.batch_alter_table("user_account") as table:
        table.add_column(
            sa.Column(
                "password_must_change", sa.Boolean(), nullable=False, server_default=sa.false()
            )
        )
        table.drop_column("failed_login_count")
        table.drop_column("locked_until")
    with op.batch_alter_table("user_account") as table:
        table.alter_column("password_must_change", server_default=None)
    op.create_table(
        "role_proposal",
        sa.Column(
            "user_id",
            sa.Integer(),
            sa.ForeignKey("user_account.id", ondelete="CASCADE"),
            primary_key=True,
        ),
        sa.Column("role", sa.String(20), primary_key=True),
        sa.Column(
            "proposed_by_id",
            sa.Integer(),
            sa.ForeignKey("user_account.id", ondelete="SET NULL"),
            nullable=True,
        ),
        timestamp("proposed_at"),
        sa.CheckConstraint("role IN ('clinician', 'therapist')", name="role"),
    )
    op.create_table(
        "login_throttle",
        sa.Column("key", sa.String(64), primary_key=True),
        sa.Column("failures", sa.Integer(), nullable=False),
        timestamp("last_failure_at"),
        timestamp("blocked_until"),
    )


def downgrade() -> None:
    op.drop_table("login_throttle")
    op.drop_table("role_proposal")
    with op.batch_alter_table("user_account") as table:
        table.add_column(
            sa.Column("failed_login_count", sa.Integer(), nullable=False, server_default="0")
        )
        table.add_column(sa.Column("locked_until", sa.DateTime(timezone=True), nullable=True))
        table.drop_column("password_must_change")
    with op.batch_alter_table("user_account") as table:
        table.alter_column("failed_login_count", server_default=None)
