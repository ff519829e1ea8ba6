"""Patient records: create, read, search and change, each audited (deleting one, with its
recordings' raw files, is ``app/removal``'s); study codes looked up for the audit log."""

from __future__ import annotations

import secrets
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from sqlalchemy import ColumnElement, Select, func, or_, select
from sqlalchemy.orm import Session

from app.audit.service import AuditedQuery
from app.audit.trail import Trail
from app.core.db import count_rows
from app.core.errors import ConflictError
from app.core.schemas import MAX_ID, refuse_clearing
from app.identity.deps import ensure_role_holder, get_readable
from app.identity.models import User
from app.patients.models import Patient
from app.patients.schemas import PatientCreate, PatientUpdate

# What a clinician records about a patient: the fields of its form, and those its audit
# trail snapshots.
PATIENT_FIELDS = (
    "study_code",
    "name",
    "date_of_birth",
    "hospital_number",
    "sex",
    "diagnosis",
    "stage",
    "affected_side",
    "notes",
)
REQUIRED_FIELDS = ("study_code", "name", "sex", "diagnosis", "stage", "affected_side")
STUDY_CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"  # no 0/O or 1/I to misread


def patient_snapshot(patient: Patient) -> dict[str, Any]:
    return {field: getattr(patient, field) for field in PATIENT_FIELDS}


TRAIL = Trail("patient", snapshot=patient_snapshot, patient_of=lambda patient: patient.id)


@dataclass(frozen=True)
class PatientFilter:
    q: str | None = None
    diagnosis: str | None = None
    stage: str | None = None
    sex: str | None = None
    affected_side: str | None = None


# What admins read of a list's parameters in the audit log: the choices from fixed lists
# and the paging. The search term (a study code, name or hospital number) and the
# diagnosis (free text, which could hold anything typed) are stored only redacted.
READABLE_LIST_PARAMETERS = frozenset({"stage", "sex", "affected_side", "limit", "offset"})


def list_query(filters: PatientFilter, *, limit: int, offset: int) -> AuditedQuery:
    """The list's query parameters as its audit row keeps them."""
    values = {**asdict(filters), "limit": limit, "offset": offset}
    return AuditedQuery(values, READABLE_LIST_PARAMETERS)


def new_study_code() -> str:
    """A random code that reveals nothing about the patient or the order of enrolment."""
    return "P-" + "".join(secrets.choice(STUDY_CODE_ALPHABET) for _ in range(8))


def _ensure_unique(session: Session, fields: dict[str, Any], *, exclude_id: int | None = None):
    # Study codes are one code whatever their case (the unique index is on lower(study_code)).
    checks = (
        ("study_code", func.lower(Patient.study_code), str.lower, " (in any case)"),
        ("hospital_number", Patient.hospital_number, str, ""),
    )
    for name, column, normal, note in checks:
        value = fields.get(name)
        if value is None:
            continue
        query = select(Patient.id).where(column == normal(value), Patient.id != (exclude_id or 0))
        if session.scalar(query) is not None:
            raise ConflictError(f"another patient already has this {name.replace('_', ' ')}{note}")


def create_patient(*, session: Session, data: PatientCreate, actor: User) -> Patient:
    fields = {**data.model_dump(), "study_code": data.study_code or new_study_code()}
    _ensure_unique(session, fields)
    patient = Patient(**fields, created_by_id=actor.id)
    return TRAIL.insert(session, actor, patient)


def get_patient(*, session: Session, patient_id: int, user: User) -> Patient:
    """The patient, or NotFoundError; checks that ``user`` may see patient records at all."""
    return get_readable(session, Patient, patient_id, "patient", user)


def view_patient(*, session: Session, patient_id: int, user: User) -> Patient:
    return TRAIL.view(session, user, get_patient(session=session, patient_id=patient_id, user=user))


def _like(term: str) -> str:
    escaped = term.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return f"%{escaped}%"


def _search_condition(q: str, user: User) -> ColumnElement[bool]:
    """Study code for everyone; name and hospital number only for those who may see them."""
    by_code = Patient.study_code.ilike(_like(q), escape="\\")
    if not user.is_clinical:
        return by_code
    return or_(by_code, Patient.name.ilike(_like(q), escape="\\"), Patient.hospital_number == q)


def _filtered(query: Select, filters: PatientFilter, user: User) -> Select:
    if filters.q:
        query = query.where(_search_condition(filters.q, user))
    for column, value in (
        (Patient.diagnosis, filters.diagnosis),
        (Patient.stage, filters.stage),
        (Patient.sex, filters.sex),
        (Patient.affected_side, filters.affected_side),
    ):
        if value is not None:
            query = query.where(column == value)
    return query


def list_patients(
    *, session: Session, filters: PatientFilter, user: User, limit: int, offset: int
) -> tuple[list[Patient], int]:
    """One page of matching patients by study code; the view audited in one row naming
    each patient shown, with the list's parameters (``list_query``)."""
    ensure_role_holder(user)
    query = _filtered(select(Patient), filters, user)
    total = count_rows(session, query)
    page = query.order_by(Patient.study_code).limit(limit).offset(offset)
    patients = list(session.scalars(page))
    TRAIL.viewed_all(session, user, patients, query=list_query(filters, limit=limit, offset=offset))
    session.commit()
    return patients, total


def update_patient(
    *, session: Session, patient_id: int, data: PatientUpdate, actor: User
) -> Patient:
    patient = get_patient(session=session, patient_id=patient_id, user=actor)
    fields = data.model_dump(exclude_unset=True)
    refuse_clearing(fields, REQUIRED_FIELDS)
    _ensure_unique(session, fields, exclude_id=patient.id)
    TRAIL.apply(session, actor, patient, fields)
    session.commit()
    return patient


def patient_id_for(*, session: Session, term: str) -> int | None:
    """The patient a filter names, by study code (any case) or else by database id.

    An id is taken as it is, without a lookup: the history of a deleted patient
    keeps its id, and must stay searchable.
    """
    term = term.strip()
    by_code = select(Patient.id).where(func.lower(Patient.study_code) == term.lower())
    found = session.scalar(by_code)
    if found is None and term.isdigit() and int(term) <= MAX_ID:
        return int(term)
    return found


def study_codes(*, session: Session, patient_ids: Iterable[int]) -> dict[int, str]:
    """The study codes of the patients among ``patient_ids`` that still exist."""
    wanted = set(patient_ids)
    if not wanted:
        return {}
    rows = session.execute(select(Patient.id, Patient.study_code).where(Patient.id.in_(wanted)))
    return {patient_id: code for patient_id, code in rows}


def known_diagnoses(*, session: Session) -> list[str]:
    """The diagnoses on record (the export filters by exact diagnosis: it offers only these)."""
    return list(session.scalars(select(Patient.diagnosis).distinct().order_by(Patient.diagnosis)))
