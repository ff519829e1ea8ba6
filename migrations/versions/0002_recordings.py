"""Recordings (uploaded files, their geometry) and their analysis runs.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON_DOCUMENT = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")


def upgrade() -> None:
    op.create_table(
        "recording",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("visit_id", sa.Integer(), nullable=False),
        sa.Column("limb", sa.String(length=8), nullable=False),
        sa.Column("affected", sa.Boolean(), nullable=False),
        sa.Column("original_filename", sa.String(length=255), nullable=False),
        sa.Column("storage_key", sa.String(length=36), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("column_map", sa.Text(), nullable=True),
        sa.Column("samples", sa.Integer(), nullable=False),
        sa.Column("duration_s", sa.Float(), nullable=False),
        sa.Column("sampling_hz", sa.Float(), nullable=False),
        sa.Column("has_pressure", sa.Boolean(), nullable=False),
        sa.Column("warnings", sa.JSON(), nullable=False),
        sa.Column("circumference_mm", sa.Float(), nullable=True),
        sa.Column("re_mm", sa.Float(), nullable=True),
        sa.Column("r0_mm", sa.Float(), nullable=True),
        sa.Column("thickness_mm", sa.Float(), nullable=True),
        sa.Column("b_mm", sa.Float(), nullable=False),
        sa.Column("chamber_width_mm", sa.Float(), nullable=False),
        sa.Column("test", sa.String(length=16), nullable=False),
        sa.Column("pressures_mmhg", sa.JSON(), nullable=True),
        sa.Column("gauge_site_cm", sa.Float(), nullable=True),
        sa.Column("uploaded_by_id", sa.Integer(), nullable=True),
        sa.Column("uploaded_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("limb IN ('left', 'right')", name=op.f("ck_recording_limb_known")),
        sa.CheckConstraint(
            "test IN ('two-chamber', 'single')", name=op.f("ck_recording_test_known")
        ),
        sa.ForeignKeyConstraint(
            ["uploaded_by_id"],
            ["user_account.id"],
            name=op.f("fk_recording_uploaded_by_id_user_account"),
            ondelete="SET NULL",
        ),
        sa.ForeignKeyConstraint(
            ["visit_id"], ["visit.id"], name=op.f("fk_recording_visit_id_visit"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_recording")),
        sa.UniqueConstraint("storage_key", name=op.f("uq_recording_storage_key")),
    )
    op.create_index(op.f("ix_recording_visit_id"), "recording", ["visit_id"], unique=False)
    op.create_table(
        "analysis_run",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("recording_id", sa.Integer(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("progress", sa.Float(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("estimator_version", sa.String(length=32), nullable=True),
        sa.Column("parameters", JSON_DOCUMENT, nullable=False),
        sa.Column("result", JSON_DOCUMENT, nullable=True),
        sa.Column("mu_kpa", sa.Float(), nullable=True),
        sa.Column("mu_ci95_low_kpa", sa.Float(), nullable=True),
        sa.Column("mu_ci95_high_kpa", sa.Float(), nullable=True),
        sa.Column("k_m2", sa.Float(), nullable=True),
        sa.Column("k_ci95_low_m2", sa.Float(), nullable=True),
        sa.Column("k_ci95_high_m2", sa.Float(), nullable=True),
        sa.Column("k_status", sa.String(length=32), nullable=True),
        sa.Column("requested_by_id", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("dispatched_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed')",
            name=op.f("ck_analysis_run_status_known"),
        ),
        sa.CheckConstraint(
            "progress >= 0 AND progress <= 1", name=op.f("ck_analysis_run_progress_fraction")
        ),
        sa.ForeignKeyConstraint(
            ["recording_id"],
            ["recording.id"],
            name=op.f("fk_analysis_run_recording_id_recording"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["requested_by_id"],
            ["user_account.id"],
            name=op.f("fk_analysis_run_requested_by_id_user_account"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_analysis_run")),
    )
    op.create_index(
        "ix_analysis_run_recording_id_id", "analysis_run", ["recording_id", "id"], unique=False
    )
    op.create_index("ix_analysis_run_status", "analysis_run", ["status"], unique=False)


def downgrade() -> None:
    op.drop_index("ix_analysis_run_status", table_name="analysis_run")
    op.drop_index("ix_analysis_run_recording_id_id", table_name="analysis_run")
    op.drop_table("analysis_run")
    op.drop_index(op.f("ix_recording_visit_id"), table_name="recording")
    op.drop_table("recording")
