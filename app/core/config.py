"""Service settings, read from ``CHAMBERLAB_*`` environment variables.

The defaults describe the embedded mode: SQLite under ``./var/``, jobs run in
the web process, no Redis. Production refuses the embedded secret key.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, ValidationError, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.core.errors import ConfigurationError
from app.core.validation import validation_problems

EMBEDDED_SECRET_KEY = "chamberlab-embedded-default-secret-not-for-production"
MIN_PRODUCTION_SECRET_LENGTH = 32


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="CHAMBERLAB_", extra="ignore")

    env: Literal["embedded", "development", "production"] = "embedded"
    database_url: str = "sqlite:///./var/chamberlab.db"
    redis_url: str | None = None
    data_dir: Path = Path("var/data")
    secret_key: SecretStr = SecretStr(EMBEDDED_SECRET_KEY)
    session_idle_minutes: int = 30
    session_absolute_hours: int = 12
    # Failed log-ins back off 1, 2, 4 … s up to this, per address and per address and e-mail.
    login_backoff_max_s: int = Field(default=300, ge=1)
    login_address_free_failures: int = Field(default=10, ge=0)
    upload_max_bytes: int = 50 * 1024 * 1024
    # Uploads one server process reads at once; more wait their turn (see app/uploads/slots.py).
    upload_concurrency: int = Field(default=2, ge=1)
    job_time_limit_s: int = 600
    sweeper_interval_s: int = 30
    seed_demo: bool = True
    # After every succeeded analysis: nothing, a check against the model, or a calibration.
    auto_simulation: Literal["off", "check", "calibration"] = "off"

    @model_validator(mode="after")
    def _refuse_weak_production_secret(self) -> Settings:
        if self.env != "production":
            return self
        secret = self.secret_key.get_secret_value()
        if secret == EMBEDDED_SECRET_KEY:
            raise ValueError(
                "CHAMBERLAB_SECRET_KEY is the embedded default; production needs its own secret"
            )
        if len(secret) < MIN_PRODUCTION_SECRET_LENGTH:
            raise ValueError(
                f"CHAMBERLAB_SECRET_KEY must be at least {MIN_PRODUCTION_SECRET_LENGTH} "
                "characters in production"
            )
        return self

    @property
    def is_embedded(self) -> bool:
        return self.env == "embedded"

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    @property
    def seeds_demo_clinic(self) -> bool:
        """Only the embedded SQLite database gets the demo users (their passwords are public):
        a shared database reached without CHAMBERLAB_ENV set must never receive them."""
        return self.is_embedded and self.is_sqlite and self.seed_demo


def load_settings(**overrides: Any) -> Settings:
    """Build settings from the environment, turning validation errors into one clear message."""
    try:
        return Settings(**overrides)
    except ValidationError as error:
        problems = validation_problems(error, whole="settings")
        raise ConfigurationError(f"invalid chamberlab settings: {problems}") from None


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return load_settings()
