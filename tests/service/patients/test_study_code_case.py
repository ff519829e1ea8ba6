"""Study codes are one code whatever their case: in the API, in the database's own index,
and in the audit log's patient filter."""

from __future__ import annotations

import uuid

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.exc import IntegrityError

from app.core.db import session_factory
from app.patients.models import Patient
from app.patients.service import patient_id_for
from tests.service.accounts import Account
from tests.service.records import patient_fields

PATIENTS = "/api/v1/patients"


def body(code: str) -> dict[str, object]:
    return patient_fields(hospital_number=f"H-{uuid.uuid4().hex[:8]}", study_code=code)


def test_a_code_differing_only_in_case_is_a_409(
    pg_client: TestClient, accounts: dict[str, Account]
) -> None:
    headers = accounts["clinician"].headers
    code = f"S-ab{uuid.uuid4().hex[:6]}"
    created = pg_client.post(PATIENTS, json=body(code), headers=headers)
    assert created.status_code == 201, created.text
    clash = pg_client.post(PATIENTS, json=body(code.upper()), headers=headers)
    assert clash.status_code == 409
    assert "study code" in clash.json()["detail"] and "any case" in clash.json()["detail"]
    other = pg_client.post(PATIENTS, json=body(f"S-cd{uuid.uuid4().hex[:6]}"), headers=headers)
    renamed = pg_client.patch(
        f"{PATIENTS}/{other.json()['id']}", json={"study_code": code.swapcase()}, headers=headers
    )
    assert renamed.status_code == 409


def test_the_database_refuses_a_case_twin_on_its_own(postgres_url: str) -> None:
    code = f"S-ef{uuid.uuid4().hex[:6]}"
    with session_factory(postgres_url)() as session:
        session.add(Patient(**{**body(code), "date_of_birth": None}))
        session.commit()
        session.add(Patient(**{**body(code.upper()), "date_of_birth": None}))
        with pytest.raises(IntegrityError, match="uq_patient_study_code_lower"):
            session.commit()


def test_the_audit_filter_finds_a_patient_by_code_in_any_case(
    pg_client: TestClient, accounts: dict[str, Account], postgres_url: str
) -> None:
    code = f"S-gh{uuid.uuid4().hex[:6]}"
    created = pg_client.post(PATIENTS, json=body(code), headers=accounts["clinician"].headers)
    with session_factory(postgres_url)() as session:
        for term in (code, code.upper(), code.lower(), f"  {code.swapcase()} "):
            assert patient_id_for(session=session, term=term) == created.json()["id"]
