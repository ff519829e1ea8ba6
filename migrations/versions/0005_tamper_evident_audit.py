"""The audit trail refuses TRUNCATE, carries a hash chain, and the runtime role may only
add to it and read it.

The migration runs as the owner role (``CHAMBERLAB_MIGRATION_DATABASE_URL``); the runtime
role (the user of ``CHAMBERLAB_DATABASE_URL``) gets the rights the service needs and no
more: on ``audit_event`` SELECT and INSERT only (with its id sequence), never ownership,
so that it can neither change, delete nor truncate rows nor drop or disable the triggers.
When both URLs name the same role there is no one to grant anything to, and nothing is
granted. SQLite has no roles: there only the columns change (its triggers already refuse
UPDATE and DELETE, and it has no TRUNCATE).

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

NO_TRUNCATE = (
    "CREATE TRIGGER audit_event_no_truncate BEFORE TRUNCATE ON audit_event "
    "FOR EACH STATEMENT EXECUTE FUNCTION audit_event_append_only()"
)
DROP_NO_TRUNCATE = "DROP TRIGGER IF EXISTS audit_event_no_truncate ON audit_event"


def runtime_role() -> str | None:
    """The role the service runs as, when it is not the role running this migration."""
    attributes = op.get_context().config.attributes if op.get_context().config else {}
    role = attributes.get("runtime_role")
    if not role:
        return None
    bind = op.get_bind()
    if role == bind.scalar(sa.text("SELECT current_user")):
        return None
    if bind.scalar(sa.text("SELECT 1 FROM pg_roles WHERE rolname = :r"), {"r": role}) is None:
        raise RuntimeError(
            f"the runtime role {role!r} (the user of CHAMBERLAB_DATABASE_URL) does not exist; "
            "create it (CREATE ROLE ... LOGIN) before migrating"
        )
    return role


def grant_statements(role: str) -> list[str]:
    """What the runtime role may do: rows of every table, but only add to and read the log."""
    return [
        f"GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA public TO {role}",
        f"GRANT USAGE, SELECT ON ALL SEQUENCES IN SCHEMA public TO {role}",
        f"REVOKE ALL ON audit_event FROM {role}",
        f"GRANT SELECT, INSERT ON audit_event TO {role}",
        f"REVOKE ALL ON alembic_version FROM {role}",
        f"GRANT SELECT ON alembic_version TO {role}",
        # Tables and sequences that later migrations create (as this owner) come granted.
        "ALTER DEFAULT PRIVILEGES IN SCHEMA public "
        f"GRANT SELECT, INSERT, UPDATE, DELETE ON TABLES TO {role}",
        f"ALTER DEFAULT PRIVILEGES IN SCHEMA public GRANT USAGE, SELECT ON SEQUENCES TO {role}",
    ]


def upgrade() -> None:
    op.add_column("audit_event", sa.Column("prev_digest", sa.String(64)))
    op.add_column("audit_event", sa.Column("digest", sa.String(64)))
    if op.get_bind().dialect.name != "postgresql":
        return
    op.execute(NO_TRUNCATE)
    role = runtime_role()
    if role is not None:
        quoted = op.get_bind().dialect.identifier_preparer.quote(role)
        for statement in grant_statements(quoted):
            op.execute(statement)


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute(DROP_NO_TRUNCATE)
        role = runtime_role()
        if role is not None:
            quoted = op.get_bind().dialect.identifier_preparer.quote(role)
            op.execute(
                "ALTER DEFAULT PRIVILEGES IN SCHEMA public "
                f"REVOKE SELECT, INSERT, UPDATE, DELETE ON TABLES FROM {quoted}"
            )
            op.execute(
                "ALTER DEFAULT PRIVILEGES IN SCHEMA public "
                f"REVOKE USAGE, SELECT ON SEQUENCES FROM {quoted}"
            )
    # Plain ALTER TABLE on both (SQLite >= 3.35): a batch rebuild would lose SQLite's triggers.
    op.execute("ALTER TABLE audit_event DROP COLUMN digest")
    op.execute("ALTER TABLE audit_event DROP COLUMN prev_digest")
