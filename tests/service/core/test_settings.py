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


@pytest.fixture(autouse=True)
def fresh_settings(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for name in ("ENV", "DATABASE_URL", "REDIS_URL", "DATA_DIR", "SECRET_KEY"):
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
    assert load_settings(env=env, database_url=database_url).seeds_demo_clinic is seeds
    assert not load_settings(env=env, database_url=database_url, seed_demo=False).seeds_demo_clinic


def test_settings_come_from_prefixed_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CHAMBERLAB_ENV", "production")
    monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", "postgresql+psycopg://db/clinic")
    monkeypatch.setenv("CHAMBERLAB_REDIS_URL", "redis://queue:6379/0")
    monkeypatch.setenv("CHAMBERLAB_DATA_DIR", "/srv/chamberlab")
    monkeypatch.setenv("CHAMBERLAB_SECRET_KEY", "s" * 40)
    settings = get_settings()
    assert not settings.is_embedded
    assert settings.database_url == "postgresql+psycopg://db/clinic"
    assert settings.redis_url == "redis://queue:6379/0"
    assert settings.data_dir == Path("/srv/chamberlab")
    assert settings.secret_key.get_secret_value() == "s" * 40
    assert "s" * 40 not in repr(settings)


@pytest.mark.parametrize(
    ("secret", "message"),
    [(None, "embedded default"), (EMBEDDED_SECRET_KEY, "embedded default"), ("short", "at least")],
)
def test_production_refuses_a_default_or_weak_secret(
    secret: str | None, message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CHAMBERLAB_ENV", "production")
    if secret is not None:
        monkeypatch.setenv("CHAMBERLAB_SECRET_KEY", secret)
    with pytest.raises(ConfigurationError, match=message):
        get_settings()


def test_an_unknown_environment_name_is_a_clear_error() -> None:
    with pytest.raises(ConfigurationError, match="env: Input should be 'embedded'"):
        load_settings(env="staging")
