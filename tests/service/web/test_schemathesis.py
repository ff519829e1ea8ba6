"""Property-based requests from the OpenAPI schema, as each role: the server never answers 5xx."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import schemathesis
from fastapi import FastAPI
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.schemas import OpenApiSchema

from app.audit_log.redaction import IDENTIFYING_FIELDS, REDACTED
from app.core.config import Settings
from app.core.db import get_engine
from app.core.migrate import upgrade_database
from app.identity.roles import Role
from app.main import API_PREFIX, create_app
from tests.service.accounts import ROLE_SETS, add_user, log_in, next_client_address
from tests.service.clinic import stop_app_dispatcher
from tests.support.services import (
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    require,
)

SCHEMA_PATH = f"{API_PREFIX}/openapi.json"
EXAMPLES_PER_OPERATION = 8
# Without a login every operation but one stops at the session check.
ANONYMOUS_EXAMPLES = 3


CLINICAL_ROLES = {Role.CLINICIAN, Role.THERAPIST}
SECRET_KEYS = frozenset({"password", "password_hash", "token_hash"})
# Record types whose identifying fields only clinical roles may read.
PERSONAL_PATHS = ("/patients", "/visits", "/recordings")


def _keys(value: object) -> Iterator[tuple[str, object]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield key, item
            yield from _keys(item)
    elif isinstance(value, list):
        for item in value:
            yield from _keys(item)


def leaked_fields(path: str, body: object, *, clinical: bool) -> set[str]:
    """Fields of ``body`` that the caller may not see: secrets always; identifying fields of
    patients, visits and recordings (and their unredacted audit values) without a clinical
    role."""
    leaks = {key for key, _ in _keys(body) if key in SECRET_KEYS}
    if clinical:
        return leaks
    identifying = {field for fields in IDENTIFYING_FIELDS.values() for field in fields}
    route = path.removeprefix(API_PREFIX)
    if route.startswith(PERSONAL_PATHS):
        leaks |= {key for key, _ in _keys(body) if key in identifying}
    if route.startswith("/audit-events"):
        for key, value in _keys(body):
            if key in {"old", "new"} and isinstance(value, dict):
                leaks |= {k for k, v in value.items() if k in identifying and v != REDACTED}
    return leaks


def operation_labels() -> list[str]:
    spec = create_app(Settings(database_url="sqlite://", seed_demo=False)).openapi()
    return sorted(
        f"{method.upper()} {path}" for path, item in spec["paths"].items() for method in item
    )


@pytest.fixture(scope="module")
def fuzz_url() -> Iterator[str]:
    """A database of its own: generated calls deactivate users and delete patients at random."""
    require(ensure_postgres(), "PostgreSQL")
    database = create_scratch_database("chamberlab_fuzz")
    try:
        upgrade_database(database.url)
        yield database.url
    finally:
        get_engine(database.url).dispose()
        drop_scratch_database(database)


@pytest.fixture(scope="module")
def fuzz_app(fuzz_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[FastAPI]:
    data_dir = tmp_path_factory.mktemp("fuzz-data")
    app = create_app(Settings(database_url=fuzz_url, data_dir=data_dir, seed_demo=False))
    yield app
    stop_app_dispatcher(app)  # its sweeper must not outlive the fuzz database


@pytest.fixture(scope="module")
def schema(fuzz_app: FastAPI) -> OpenApiSchema:
    return schemathesis.openapi.from_asgi(SCHEMA_PATH, fuzz_app)


@pytest.mark.parametrize("role", [None, *ROLE_SETS], ids=lambda r: r or "anonymous")
@pytest.mark.parametrize("label", operation_labels())
def test_no_server_errors(
    label: str, role: str | None, schema: OpenApiSchema, fuzz_app: FastAPI, fuzz_url: str
) -> None:
    headers = {}
    if role is not None:
        # A fresh account: earlier generated calls may have logged out or deactivated others.
        user = add_user(fuzz_url, ROLE_SETS[role], label=f"fuzz-{role}")
        # From an address of its own: the fuzzed log-ins' failures are throttled per address.
        caller = TestClient(fuzz_app, client=(next_client_address(), 50000))
        headers = {"Authorization": f"Bearer {log_in(caller, user.email)}"}
    operation = schema.find_operation_by_label(label)
    assert operation is not None, label

    @settings(
        max_examples=EXAMPLES_PER_OPERATION if role else ANONYMOUS_EXAMPLES,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
    )
    @given(case=operation.as_strategy())
    def run(case: schemathesis.Case) -> None:
        response = case.call(headers=headers)
        assert response.status_code < 500, f"{case.method} {case.formatted_path}: {response.text}"
        if response.status_code < 300 and "json" in response.headers.get("content-type", ""):
            clinical = role is not None and bool(set(ROLE_SETS[role]) & CLINICAL_ROLES)
            leaks = leaked_fields(case.formatted_path, response.json(), clinical=clinical)
            assert not leaks, f"{case.method} {case.formatted_path} shows {leaks} to {role}"

    run()


def test_the_leak_check_finds_what_it_looks_for() -> None:
    patient = {"id": 1, "study_code": "P-1", "name": "Jan Novák", "notes": "x"}
    assert leaked_fields("/api/v1/patients/1", patient, clinical=False) == {"name", "notes"}
    assert leaked_fields("/api/v1/patients/1", patient, clinical=True) == set()
    event = {"items": [{"entity_type": "patient", "old": {"name": REDACTED}, "new": {"name": "A"}}]}
    assert leaked_fields("/api/v1/audit-events", event, clinical=False) == {"name"}
    assert leaked_fields("/api/v1/users", {"items": [{"password_hash": "h"}]}, clinical=True) == {
        "password_hash"
    }
