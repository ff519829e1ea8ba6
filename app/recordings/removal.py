"""Deleting a patient, visit or recording together with the raw files of its recordings.

The database takes the recordings with it (foreign keys cascade); the files go
right after the commit, so that no row ever names a missing file and no raw
file outlives its record. A crash between the two leaves only unreferenced
files, which the sweeper removes.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import ColumnElement, select
from sqlalchemy.orm import Session

from app.audit.trail import Trail
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore
from app.users.models import User


def delete_with_raw_files(
    *,
    session: Session,
    store: RawFileStore,
    actor: User,
    trail: Trail,
    record: Any,
    recordings: ColumnElement[bool],
) -> None:
    """Audit and delete ``record``, whose recordings ``recordings`` selects; then their files."""
    storage_keys = list(session.scalars(select(Recording.storage_key).where(recordings)))
    trail.deleted(session, actor, record)
    session.delete(record)
    session.commit()
    for storage_key in storage_keys:
        store.delete(storage_key)
