"""Settings from CHAMBERLAB_* variables; production refuses the embedded secret."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.core.config import (
    EMBEDDED_SECRET_KEY,
    ConfigurationError,
    get_settings,
    load_settings,
)
from tests.support.keys import TEST_AUDIT_KEY, TEST_SECRET_KEY

KEYS = {"secret_key": TEST_SECRET_KEY, "audit_key": TEST_AUDIT_KEY}
PG_URL = "postgresql+psycopg://clinic@db/chamberlab"


@pytest.fixture(autouse=True)
def fresh_settings(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for name in ("ENV", "DATABASE_URL", "REDIS_URL", "DATA_DIR", "SECRET_KEY", "AUDIT_KEY"):
        monkeypatch.delenv(f"CHAMBERLAB_{name}", raising=False)
    get_settings.cache_clear()
    yield
    get_settings.cache_clear()


def test_the_default_is_the_embedded_mode() -> None:
    settings = get_settings()
    assert settings.is_embedded
    assert settings.database_url == "sqlite:///./var/chamberlab.db"
    assert settings.redis_url is None
    assert settings.data_dir == Path("var/data")
    assert settings.upload_max_bytes == 50 * 1024 * 1024


@pytest.mark.parametrize(
    ("env", "database_url", "seeds"),
    [
        ("embedded", "sqlite:///./var/chamberlab.db", True),
        ("embedded", "postgresql+psycopg://clinic@db/chamberlab", False),
        ("development", "sqlite:///./var/chamberlab.db", False),
    ],
)
def test_only_the_embedded_sqlite_database_gets_the_public_demo_accounts(
    env: str, database_url: str, seeds: bool
) -> None:
    settings = load_settings(env=env, database_url=database_url, **KEYS)
    assert settings.seeds_demo_clinic is seeds
    unseeded = load_settings(env=env, database_url=database_url, seed_demo=False, **KEYS)
    assert not unseeded.seeds_demo_clinic


def test_settings_come_from_prefixed_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CHAMBERLAB_ENV", "production")
    monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", "postgresql+psycopg://db/clinic")
    monkeypatch.setenv("CHAMBERLAB_REDIS_URL", "redis://queue:6379/0")
    monkeypatch.setenv("CHAMBERLAB_DATA_DIR", "/srv/chamberlab")
    monkeypatch.setenv("CHAMBERLAB_SECRET_KEY", TEST_SECRET_KEY)
    monkeypatch.setenv("CHAMBERLAB_AUDIT_KEY", TEST_AUDIT_KEY)
    settings = get_settings()
    assert not settings.is_embedded
    assert settings.database_url == "postgresql+psycopg://db/clinic"
    assert settings.redis_url == "redis://queue:6379/0"
    assert settings.data_dir == Path("/srv/chamberlab")
    assert settings.secret_key.get_secret_value() == TEST_SECRET_KEY
    assert TEST_SECRET_KEY not in repr(settings) and TEST_AUDIT_KEY not in repr(settings)


@pytest.mark.parametrize(
    ("secret", "message"),
    [(None, "embedded default"), (EMBEDDED_SECRET_KEY, "embedded default"), ("short", "at least")],
)
def test_production_refuses_a_default_or_weak_secret(
    secret: str | None, message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CHAMBERLAB_ENV", "production")
    monkeypatch.setenv("CHAMBERLAB_AUDIT_KEY", TEST_AUDIT_KEY)
    if secret is not None:
        monkeypatch.setenv("CHAMBERLAB_SECRET_KEY", secret)
    with pytest.raises(ConfigurationError, match=message):
        get_settings()


@pytest.mark.parametrize("env", ["embedded", "development", "production"])
def test_the_embedded_secret_is_refused_on_any_database_but_the_embedded_sqlite(env: str) -> None:
    with pytest.raises(ConfigurationError, match="embedded default"):
        load_settings(env=env, database_url=PG_URL, audit_key=TEST_AUDIT_KEY)
    assert load_settings(env="embedded").secret_key.get_secret_value() == EMBEDDED_SECRET_KEY


@pytest.mark.parametrize("secret", ["a" * 32, "abcdefghijklmnopqrstuvwxyz012345", "ab12" * 10])
def test_production_refuses_a_long_but_predictable_secret(secret: str) -> None:
    with pytest.raises(ConfigurationError, match="too predictable"):
        load_settings(env="production", database_url=PG_URL, secret_key=secret,
                      audit_key=TEST_AUDIT_KEY)  # fmt: skip


@pytest.mark.parametrize("env", ["embedded", "production"])
def test_a_missing_audit_key_is_refused_outside_the_embedded_sqlite_database(env: str) -> None:
    with pytest.raises(ConfigurationError, match="CHAMBERLAB_AUDIT_KEY is not set"):
        load_settings(env=env, database_url=PG_URL, secret_key=TEST_SECRET_KEY)
    assert load_settings(env="embedded").audit_key is None  # a local key is made (audit/chain)


def test_the_audit_key_must_not_be_the_secret_key() -> None:
    with pytest.raises(ConfigurationError, match="must not be the same"):
        load_settings(database_url=PG_URL, secret_key=TEST_SECRET_KEY, audit_key=TEST_SECRET_KEY)


def test_an_unknown_environment_name_is_a_clear_error() -> None:
    with pytest.raises(ConfigurationError, match="env: Input should be 'embedded'"):
        load_settings(env="staging")
