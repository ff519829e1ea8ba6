"""Property-based requests from the OpenAPI schema, as each role: the server never answers 5xx."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import schemathesis
from fastapi import FastAPI
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.schemas import OpenApiSchema

from app.core.config import Settings
from app.core.db import get_engine
from app.core.migrate import upgrade_database
from app.main import API_PREFIX, create_app
from tests.service.accounts import ROLE_SETS, add_user, log_in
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
def fuzz_app(fuzz_url: str, tmp_path_factory: pytest.TempPathFactory) -> FastAPI:
    data_dir = tmp_path_factory.mktemp("fuzz-data")
    return create_app(Settings(database_url=fuzz_url, data_dir=data_dir, seed_demo=False))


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
        headers = {"Authorization": f"Bearer {log_in(TestClient(fuzz_app), user.email)}"}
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

    run()
