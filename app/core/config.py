"""Service settings, read from ``CHAMBERLAB_*`` environment variables.

The defaults describe the embedded mode: SQLite under ``./var/``, jobs run in
the web process, no Redis. Anything but the embedded SQLite database refuses the
embedded secret key and needs an audit key of its own; production refuses weak ones.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, ValidationError, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.core.entropy import estimated_entropy_bits
from app.core.errors import ConfigurationError
from app.core.validation import validation_problems

EMBEDDED_SECRET_KEY = "chamberlab-embedded-default-secret-not-for-production"
MIN_PRODUCTION_SECRET_LENGTH = 32
MIN_PRODUCTION_SECRET_BITS = 128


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
    # Every other request body (JSON, forms), and how long any body may take to arrive.
    json_max_bytes: int = Field(default=1024 * 1024, ge=1024)
    body_read_timeout_s: float = Field(default=60.0, gt=0)
    # Uploads one server process reads at once; more wait their turn (see app/uploads/slots.py).
    upload_concurrency: int = Field(default=2, ge=1)
    # Helper processes that read uploaded files, and how long one file may take to read.
    upload_check_processes: int = Field(default=2, ge=1)
    upload_check_time_limit_s: float = Field(default=20.0, gt=0)
    job_time_limit_s: int = 600
    sweeper_interval_s: int = 10
    # A running job's lease on its row, renewed by a heartbeat every sixth of it; the sweeper
    # requeues a run whose lease has expired (its worker is gone), whatever its time limit.
    job_lease_s: int = Field(default=30, ge=2)
    # Simulations and treatment plans (one queue) one user may have queued or running at
    # once; more get 429.
    simulations_per_user: int = Field(default=3, ge=1)
    seed_demo: bool = True
    # After every succeeded analysis: nothing, a check against the model, or a calibration.
    auto_simulation: Literal["off", "check", "calibration"] = "off"
    # The owner role's URL for `chamberlab migrate` (default: database_url, one role for both).
    migration_database_url: str | None = None
    # HMAC key of the audit trail's hash chain; kept apart from the database and the secret key.
    audit_key: SecretStr | None = None
    # Key of `chamberlab backup --encrypt` and of restoring an encrypted backup.
    backup_key: SecretStr | None = None
    # Printed at the head of every report for the patient record.
    clinic_name: str = Field(default="chamberlab clinic", min_length=1, max_length=120)

    @model_validator(mode="after")
    def _refuse_weak_production_secret(self) -> Settings:
        secret = self.secret_key.get_secret_value()
        shared = self.env == "production" or not self.is_sqlite
        if secret == EMBEDDED_SECRET_KEY and shared:
            raise ValueError(
                "CHAMBERLAB_SECRET_KEY is the embedded default; only the embedded SQLite "
                "database may use it (this one needs its own secret)"
            )
        audit_key = None if self.audit_key is None else self.audit_key.get_secret_value()
        if audit_key is None and shared:
            raise ValueError(
                "CHAMBERLAB_AUDIT_KEY is not set; only the embedded SQLite database may do without"
            )
        if audit_key is not None and audit_key == secret:
            raise ValueError("CHAMBERLAB_AUDIT_KEY must not be the same as CHAMBERLAB_SECRET_KEY")
        if self.env != "production":
            return self
        if len(secret) < MIN_PRODUCTION_SECRET_LENGTH:
            raise ValueError(
                f"CHAMBERLAB_SECRET_KEY must be at least {MIN_PRODUCTION_SECRET_LENGTH} "
                "characters in production"
            )
        for name, value in (("SECRET_KEY", secret), ("AUDIT_KEY", audit_key or "")):
            if estimated_entropy_bits(value) < MIN_PRODUCTION_SECRET_BITS:
                raise ValueError(
                    f"CHAMBERLAB_{name} is too predictable for production (an estimated "
                    f"{estimated_entropy_bits(value):.0f} bits of randomness, at least "
                    f"{MIN_PRODUCTION_SECRET_BITS} needed): generate one with "
                    '`python3 -c "import secrets; print(secrets.token_urlsafe(48))"`'
                )
        return self

    @property
    def is_embedded(self) -> bool:
        return self.env == "embedded"

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    @property
    def migration_url(self) -> str:
        return self.migration_database_url or self.database_url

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
