"""One app on the session's PostgreSQL database, with a logged-in account per role set."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.main import create_app
from tests.service.accounts import ROLE_SETS, TEST_PASSWORD, Account, add_user, log_in


@pytest.fixture(scope="session")
def pg_client(postgres_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = Settings(
        env="embedded",
        database_url=postgres_url,
        data_dir=tmp_path_factory.mktemp("data"),
        redis_url=None,
        seed_demo=False,
    )
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture(scope="session")
def accounts(postgres_url: str, pg_client: TestClient) -> dict[str, Account]:
    """One logged-in account per ROLE_SETS entry, shared by the whole test session."""
    made = {}
    for name, roles in ROLE_SETS.items():
        user = add_user(postgres_url, roles, label=name)
        made[name] = Account(user=user, password=TEST_PASSWORD, token=log_in(pg_client, user.email))
    return made
