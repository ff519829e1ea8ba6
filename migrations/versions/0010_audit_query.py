"""The audit trail keeps the query parameters of a read (identifying values redacted).

A nullable column: the rows written before it hold NULL, which their digests never
covered (app/audit/chain.py: LATER_COLUMNS), so the chain stays intact.

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("audit_event", sa.Column("query", sa.JSON(), nullable=True))


def downgrade() -> None:
    kept = op.get_bind().scalar(sa.text("SELECT count(*) FROM audit_event WHERE query IS NOT NULL"))
    if kept:
        # Audit rows cannot be changed, and their digests cover the column where it is set.
        raise RuntimeError(
            f"{kept} audit rows hold query parameters covered by the hash chain; "
            "the column cannot be removed"
        )
    # Plain ALTER TABLE on both (SQLite >= 3.35): a batch rebuild would lose SQLite's triggers.
    op.execute("ALTER TABLE audit_event DROP COLUMN query")
