"""Fixtures every service test uses: migrated databases, app clients, users of each role,
one app on the session's PostgreSQL database, and small clinics (``tests/service/clinic.py``).

PostgreSQL tests share one scratch database per test session (built by the
migrations, dropped at the end), so tests make their own rows with unique names
rather than expecting an empty database.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.core.db import dispose_engines
from app.core.migrate import upgrade_database
from app.identity.roles import Role
from app.main import create_app
from tests.service.accounts import (
    ROLE_SETS,
    TEST_PASSWORD,
    Account,
    add_user,
    log_in,
    next_client_address,
)
from tests.service.clinic import Clinic, recording_csv, stop_dispatcher
from tests.service.records import new_patient, new_visit
from tests.support.services import (
    create_scratch_database,
    drop_scratch_database,
    ensure_postgres,
    require,
)


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """A migrated scratch PostgreSQL database of this test session's own."""
    require(ensure_postgres(), "PostgreSQL")
    database = create_scratch_database()
    try:
        upgrade_database(database.url)
        yield database.url
    finally:
        dispose_engines()
        drop_scratch_database(database)


@pytest.fixture
def sqlite_url(tmp_path: Path) -> str:
    """A migrated SQLite database file in the test's tmp_path."""
    url = f"sqlite:///{tmp_path / 'chamberlab.db'}"
    upgrade_database(url)
    return url


@pytest.fixture
def make_settings(tmp_path: Path) -> Callable[..., Settings]:
    """Settings for a database URL: embedded mode, data under tmp_path, no Redis, no demo."""

    def make(database_url: str, **overrides: object) -> Settings:
        values: dict[str, object] = {
            "env": "embedded",
            "database_url": database_url,
            "data_dir": tmp_path / "data",
            "redis_url": None,
            "seed_demo": False,
        }
        values.update(overrides)
        return Settings(**values)

    return make


@pytest.fixture
def make_client(make_settings: Callable[..., Settings]) -> Iterator[Callable[..., TestClient]]:
    """A TestClient on ``create_app`` for a database URL; closed after the test."""
    clients: list[TestClient] = []

    def make(database_url: str, *, headers: dict[str, str] | None = None, **overrides: object):
        # Each client calls from an address of its own, as another browser would: failed
        # log-ins are throttled per address, and one test's must not hold up another's.
        address = next_client_address()
        app = create_app(make_settings(database_url, **overrides))
        client = TestClient(app, headers=headers, client=(address, 50000))
        clients.append(client)
        return client

    yield make
    for client in clients:
        stop_dispatcher(client)  # a sweeper of its own must not outlive its database
        client.close()


@pytest.fixture
def make_account(
    make_client: Callable[..., TestClient],
) -> Callable[[str, tuple[Role, ...]], Account]:
    """A new user with ``roles`` on ``database_url``, logged in."""

    def make(database_url: str, roles: tuple[Role, ...]) -> Account:
        user = add_user(database_url, roles, label="-".join(sorted(roles)))
        token = log_in(make_client(database_url), user.email)
        return Account(user=user, password=TEST_PASSWORD, token=token)

    return make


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
        stop_dispatcher(client)  # its sweeper must not outlive the session's database


@pytest.fixture(scope="session")
def accounts(postgres_url: str, pg_client: TestClient) -> dict[str, Account]:
    """One logged-in account per ROLE_SETS entry, shared by the whole test session."""
    made = {}
    for name, roles in ROLE_SETS.items():
        user = add_user(postgres_url, roles, label=name)
        made[name] = Account(user=user, password=TEST_PASSWORD, token=log_in(pg_client, user.email))
    return made


@pytest.fixture(scope="session")
def fast_csv() -> bytes:
    return recording_csv()


@pytest.fixture
def make_clinic(
    request: pytest.FixtureRequest,
    make_client: Callable[..., TestClient],
    make_account: Callable[[str, tuple[Role, ...]], Account],
) -> Callable[..., Clinic]:
    """A clinic on ``database_url``: accounts of every role set, a patient and a visit."""

    def make(database_url: str, **overrides: object) -> Clinic:
        accounts = {name: make_account(database_url, roles) for name, roles in ROLE_SETS.items()}
        author = accounts["clinician"].user
        patient = new_patient(database_url, author)
        visit = new_visit(database_url, patient, author)
        client = make_client(database_url, **overrides)
        request.addfinalizer(lambda: stop_dispatcher(client))
        return Clinic(
            client=client,
            settings=client.app.state.settings,
            accounts=accounts,
            patient=patient,
            visit=visit,
        )

    return make


@pytest.fixture
def sqlite_clinic(sqlite_url: str, make_clinic: Callable[..., Clinic]) -> Clinic:
    return make_clinic(sqlite_url)
