"""Storing an upload as a recording, reading it back, and correcting what was said about it.

A recording is the uploaded file (kept unchanged in the raw-file store) and what was
said about the limb. Queuing its analysis is the analysis domain's; the upload, which
does both in one transaction, is ``app/uploads``'.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.audit.service import AuditedQuery, record_event
from app.audit.trail import Trail
from app.core.errors import ConflictError, NotFoundError, UnprocessableError
from app.core.schemas import refuse_clearing
from app.core.validation import validation_problems
from app.identity.models import User
from app.recordings.file_check import FILE_CHECKER, FileSummary
from app.recordings.models import Limb, Recording
from app.recordings.parameters import AnalysisParameters
from app.recordings.schemas import RecordingUpdate
from app.recordings.storage import RawFileStore, sha256_hex
from app.visits.models import Visit
from app.visits.service import get_visit
from estimator.errors import EstimatorError

T = TypeVar("T")

FILENAME_MAX = 255


class DuplicateRecordingError(ConflictError, status_code=409, code="duplicate_recording"):
    """The visit already holds a file with these very bytes; the uploader must confirm."""

    def __init__(self, existing_recording_id: int) -> None:
        super().__init__(
            f"this visit already has this file (recording {existing_recording_id}, same sha256); "
            "upload it again with allow_duplicate=true to store a second copy"
        )
        self.existing_recording_id = existing_recording_id


def recording_snapshot(recording: Recording) -> dict[str, Any]:
    """The audited fields of a recording (its bytes are identified by their sha256)."""
    return {
        "visit_id": recording.visit_id,
        "limb": recording.limb,
        "affected": recording.affected,
        "original_filename": recording.original_filename,
        "sha256": recording.sha256,
        "gauge_site_cm": recording.gauge_site_cm,
    }


TRAIL = Trail(
    "recording",
    snapshot=recording_snapshot,
    patient_of=lambda recording: recording.visit.patient_id,
)


@dataclass(frozen=True)
class Upload:
    """An uploaded file with the form fields that describe it."""

    data: bytes
    filename: str
    limb: Limb
    affected: bool
    parameters: AnalysisParameters
    column_map: str | None = None
    gauge_site_cm: float | None = None
    allow_duplicate: bool = False


def clean_filename(name: str | None) -> str:
    """The uploader's filename as metadata: printable, bounded, never a path."""
    base = (name or "").replace("\\", "/").rsplit("/", 1)[-1]
    printable = "".join(ch for ch in base if ch.isprintable())
    return printable[-FILENAME_MAX:] or "upload"


def checked(build: Callable[[], T]) -> T:
    """``build()``, with the estimator's and pydantic's complaints answered as 422."""
    try:
        return build()
    except EstimatorError as error:
        raise UnprocessableError(str(error)) from None
    except ValidationError as error:
        raise UnprocessableError(validation_problems(error, whole="input")) from None
    except ValueError as error:
        raise UnprocessableError(str(error)) from None


def check_upload(upload: Upload) -> FileSummary:
    """Read the file as the job will (in the helper process); a bad file or geometry is
    refused here with 422."""
    checked(upload.parameters.check)
    return checked(
        lambda: FILE_CHECKER.check(
            upload.data,
            filename=upload.filename,
            column_map=upload.column_map,
            initial_circumference_mm=upload.parameters.initial_circumference_mm(),
        )
    )


def recording_geometry(parameters: AnalysisParameters) -> dict[str, Any]:
    """The geometry columns of a recording row, as entered at upload.

    The geometry belongs to each run, which keeps every parameter it used (the same file
    may be analysed again with a corrected R₀). The recording's columns are the record
    of what was entered at upload, which the API shows; nothing is computed from them,
    and a parameter added to the list gets no column here.
    """
    columns = set(Recording.__table__.c.keys())
    return {
        name: value for name, value in parameters.model_dump(mode="json").items() if name in columns
    }


@contextmanager
def new_recording(
    *, session: Session, store: RawFileStore, visit_id: int, upload: Upload, actor: User
) -> Iterator[Recording]:
    """Check and store the file, and yield its new recording (flushed, audited); the caller
    adds to the same transaction, which commits when the block ends. Nothing is left
    half-stored on error: the transaction rolls back and the file is removed."""
    visit = get_visit(session=session, visit_id=visit_id, user=actor)
    parsed = check_upload(upload)
    digest = sha256_hex(upload.data)
    if not upload.allow_duplicate:
        refuse_duplicate(session, visit_id=visit.id, sha256=digest)
    stored = store.save(upload.data, sha256=digest)
    try:
        recording = Recording(
            visit_id=visit.id,
            limb=upload.limb.value,
            affected=upload.affected,
            original_filename=upload.filename,
            storage_key=stored.storage_key,
            sha256=stored.sha256,
            size_bytes=stored.size_bytes,
            column_map=upload.column_map,
            samples=parsed.samples,
            duration_s=parsed.duration_s,
            sampling_hz=parsed.sampling_hz,
            has_pressure=parsed.has_pressure,
            warnings=list(parsed.warnings),
            gauge_site_cm=upload.gauge_site_cm,
            **recording_geometry(upload.parameters),
            uploaded_by_id=actor.id,
        )
        session.add(recording)
        session.flush()
        yield recording
        TRAIL.created(session, actor, recording)
        session.commit()
    except BaseException:
        session.rollback()
        store.delete(stored.storage_key)
        raise


def refuse_duplicate(session: Session, *, visit_id: int, sha256: str) -> None:
    """A second copy of the same bytes in one visit is almost always a slip: ask first."""
    existing = session.scalar(
        select(Recording.id)
        .where(Recording.visit_id == visit_id, Recording.sha256 == sha256)
        .order_by(Recording.id)
        .limit(1)
    )
    if existing is not None:
        raise DuplicateRecordingError(existing)


def get_recording(*, session: Session, recording_id: int, user: User) -> tuple[Recording, Visit]:
    """The recording and its visit, when the user may see the patient (404 otherwise)."""
    recording = session.get(Recording, recording_id)
    if recording is None:
        raise NotFoundError(f"recording {recording_id} not found")
    visit = get_visit(session=session, visit_id=recording.visit_id, user=user)
    return recording, visit


def list_recordings(
    *, session: Session, visit_id: int, user: User, limb: Limb | None = None
) -> list[Recording]:
    """The visit's recordings in upload order, optionally of one limb; the view is audited."""
    visit = get_visit(session=session, visit_id=visit_id, user=user)
    query = select(Recording).where(Recording.visit_id == visit.id)
    if limb is not None:
        query = query.where(Recording.limb == limb.value)
    recordings = list(session.scalars(query.order_by(Recording.id)))
    TRAIL.listed(
        session,
        user,
        patient_id=visit.patient_id,
        detail=f"list of {len(recordings)} recordings of visit {visit.id}",
        query=AuditedQuery({"limb": limb}, readable={"limb"}),
    )
    session.commit()
    return recordings


def update_recording(
    *, session: Session, recording_id: int, data: RecordingUpdate, actor: User
) -> Recording:
    """Correct what was said about the limb; the geometry changes only through re-analysis."""
    recording, _ = get_recording(session=session, recording_id=recording_id, user=actor)
    fields = data.model_dump(exclude_unset=True)
    refuse_clearing(fields, ("limb", "affected"))
    TRAIL.apply(session, actor, recording, fields)
    session.commit()
    return recording


def download_raw(
    *, session: Session, store: RawFileStore, recording_id: int, user: User
) -> tuple[Recording, bytes]:
    """The original bytes, checked against their sha256; the download is audited."""
    recording, visit = get_recording(session=session, recording_id=recording_id, user=user)
    data = store.read(recording.storage_key, sha256=recording.sha256)
    record_event(
        session,
        actor=user,
        action="download",
        entity_type="recording",
        entity_id=recording.id,
        patient_id=visit.patient_id,
        # The filename may name the patient: it goes where the audit redaction covers it.
        new={"original_filename": recording.original_filename},
        detail="raw file",
    )
    session.commit()
    return recording, data
