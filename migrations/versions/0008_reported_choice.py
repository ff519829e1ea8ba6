"""Reported values: the clinician's choice of the run (standard or calibrated) reported for
a recording, with the reason. Recordings without a choice report their upload's analysis.

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "reported_choice",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("recording_id", sa.Integer(), nullable=False),
        sa.Column("analysis_run_id", sa.Integer(), nullable=False),
        sa.Column("simulation_run_id", sa.Integer(), nullable=True),
        sa.Column("source", sa.String(length=16), nullable=False),
        sa.Column("reason", sa.Text(), nullable=False),
        sa.Column("chosen_by_id", sa.Integer(), nullable=True),
        sa.Column("chosen_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("mu_kpa", sa.Float(), nullable=True),
        sa.Column("mu_ci95_low_kpa", sa.Float(), nullable=True),
        sa.Column("mu_ci95_high_kpa", sa.Float(), nullable=True),
        sa.Column("k_m2", sa.Float(), nullable=True),
        sa.Column("k_ci95_low_m2", sa.Float(), nullable=True),
        sa.Column("k_ci95_high_m2", sa.Float(), nullable=True),
        sa.Column("k_status", sa.String(length=32), nullable=True),
        sa.CheckConstraint(
            "source IN ('standard', 'calibrated')", name=op.f("ck_reported_choice_source_known")
        ),
        sa.CheckConstraint(
            "(source = 'calibrated') = (simulation_run_id IS NOT NULL)",
            name=op.f("ck_reported_choice_calibrated_names_its_simulation"),
        ),
        sa.ForeignKeyConstraint(
            ["recording_id"],
            ["recording.id"],
            name=op.f("fk_reported_choice_recording_id_recording"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["analysis_run_id"],
            ["analysis_run.id"],
            name=op.f("fk_reported_choice_analysis_run_id_analysis_run"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["simulation_run_id"],
            ["simulation_run.id"],
            name=op.f("fk_reported_choice_simulation_run_id_simulation_run"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["chosen_by_id"],
            ["user_account.id"],
            name=op.f("fk_reported_choice_chosen_by_id_user_account"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_reported_choice")),
    )
    op.create_index(
        "ix_reported_choice_recording_id_id",
        "reported_choice",
        ["recording_id", "id"],
        unique=False,
    )


def downgrade() -> None:
    op.drop_index("ix_reported_choice_recording_id_id", table_name="reported_choice")
    op.drop_table("reported_choice")
