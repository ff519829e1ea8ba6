"""Simulation runs: re-simulations and calibrations of analysis runs.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON_DOCUMENT = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")


def upgrade() -> None:
    op.create_table(
        "simulation_run",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("analysis_run_id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("progress", sa.Float(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("parameters", JSON_DOCUMENT, nullable=False),
        sa.Column("result", JSON_DOCUMENT, nullable=True),
        sa.Column("simulator_version", sa.String(length=32), nullable=True),
        sa.Column("rmse_mm", sa.Float(), nullable=True),
        sa.Column("rmse_pct", sa.Float(), nullable=True),
        sa.Column("mu_calibrated_kpa", sa.Float(), nullable=True),
        sa.Column("mu_calibrated_ci95_low_kpa", sa.Float(), nullable=True),
        sa.Column("mu_calibrated_ci95_high_kpa", sa.Float(), nullable=True),
        sa.Column("k_calibrated_m2", sa.Float(), nullable=True),
        sa.Column("k_calibrated_ci95_low_m2", sa.Float(), nullable=True),
        sa.Column("k_calibrated_ci95_high_m2", sa.Float(), nullable=True),
        sa.Column("m_calibrated", sa.Float(), nullable=True),
        sa.Column("k_status", sa.String(length=32), nullable=True),
        sa.Column("requested_by_id", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("dispatched_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed')",
            name=op.f("ck_simulation_run_status_known"),
        ),
        sa.CheckConstraint(
            "kind IN ('check', 'calibration')", name=op.f("ck_simulation_run_kind_known")
        ),
        sa.CheckConstraint(
            "progress >= 0 AND progress <= 1", name=op.f("ck_simulation_run_progress_fraction")
        ),
        sa.ForeignKeyConstraint(
            ["analysis_run_id"],
            ["analysis_run.id"],
            name=op.f("fk_simulation_run_analysis_run_id_analysis_run"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["requested_by_id"],
            ["user_account.id"],
            name=op.f("fk_simulation_run_requested_by_id_user_account"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_simulation_run")),
    )
    op.create_index(
        "ix_simulation_run_analysis_run_id_id",
        "simulation_run",
        ["analysis_run_id", "id"],
        unique=False,
    )
    op.create_index("ix_simulation_run_status", "simulation_run", ["status"], unique=False)


def downgrade() -> None:
    op.drop_index("ix_simulation_run_status", table_name="simulation_run")
    op.drop_index("ix_simulation_run_analysis_run_id_id", table_name="simulation_run")
    op.drop_table("simulation_run")
