"""docker-compose.yml and the Dockerfile, checked as far as can be without a Docker engine."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[3]
SERVICES = {"postgres", "redis", "migrate", "api", "worker", "simulation-worker"}
LONG_RUNNING = ("postgres", "redis", "api", "worker")
WORKERS = ("worker", "simulation-worker")


@pytest.fixture(scope="module")
def compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text(encoding="utf-8"))


def test_compose_defines_the_five_services_each_long_running_one_health_checked(compose: dict):
    services = compose["services"]
    assert set(services) == SERVICES
    for name in LONG_RUNNING:
        assert services[name]["healthcheck"]["test"], name
    assert services["migrate"]["restart"] == "no"


def test_the_migration_runs_once_before_the_api_and_worker_start(compose: dict):
    services = compose["services"]
    assert services["migrate"]["command"] == ["chamberlab", "migrate"]
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    for name in ("api", *WORKERS):
        depends = services[name]["depends_on"]
        assert depends["migrate"]["condition"] == "service_completed_successfully", name
        assert depends["redis"]["condition"] == "service_healthy", name


def test_api_and_worker_share_the_raw_data_volume_at_the_data_dir(compose: dict):
    services = compose["services"]
    mounts = {name: set(services[name]["volumes"]) for name in ("api", *WORKERS)}
    for name, volumes in mounts.items():
        data_dir = services[name]["environment"]["CHAMBERLAB_DATA_DIR"]
        assert f"rawdata:{data_dir}" in volumes, name
    assert "rawdata" in compose["volumes"]


def test_every_service_of_the_image_builds_it_and_runs_in_production(compose: dict):
    for name in ("migrate", "api", *WORKERS):
        service = compose["services"][name]
        assert service["build"] == "." and service["image"] == "chamberlab:latest", name
        environment = service["environment"]
        assert environment["CHAMBERLAB_ENV"] == "production", name
        assert environment["CHAMBERLAB_REDIS_URL"].startswith("redis://redis:"), name
        assert environment["CHAMBERLAB_DATABASE_URL"].startswith("postgresql+psycopg://"), name


def test_simulations_have_a_worker_of_their_own(compose: dict):
    command = compose["services"]["simulation-worker"]["command"]
    assert command[:4] == ["chamberlab", "worker", "--queue", "simulation"]
    assert "--no-sweeper" in command  # the analysis worker runs the one sweeper
    assert "--queue" not in compose["services"]["worker"]["command"]


def test_no_secret_is_written_into_the_deployment_files(compose: dict):
    """The secret key and the database password must come from the operator's environment."""
    environment = compose["services"]["api"]["environment"]
    required = re.compile(r"\$\{CHAMBERLAB_[A-Z_]+:\?[^}]+\}")
    assert required.fullmatch(environment["CHAMBERLAB_SECRET_KEY"])
    assert required.search(environment["CHAMBERLAB_DATABASE_URL"])
    assert required.fullmatch(compose["services"]["postgres"]["environment"]["POSTGRES_PASSWORD"])
    dockerfile = (ROOT / "Dockerfile").read_text(encoding="utf-8")
    assert "SECRET" not in dockerfile and "PASSWORD" not in dockerfile


def test_the_image_runs_as_an_unprivileged_user_and_keeps_local_files_out():
    dockerfile = (ROOT / "Dockerfile").read_text(encoding="utf-8").splitlines()
    users = [line.split()[1] for line in dockerfile if line.startswith("USER ")]
    assert users and users[-1] not in {"root", "0"}
    ignored = set((ROOT / ".dockerignore").read_text(encoding="utf-8").split())
    assert {".venv", "var", ".env", ".git"} <= ignored


def test_the_service_runs_as_a_runtime_role_and_only_the_migration_as_the_owner(compose: dict):
    services = compose["services"]
    assert services["postgres"]["environment"]["POSTGRES_USER"] == "postgres"
    for name in ("api", *WORKERS):
        environment = services[name]["environment"]
        assert environment["CHAMBERLAB_DATABASE_URL"].startswith("postgresql+psycopg://chamberlab:")
        assert "CHAMBERLAB_MIGRATION_DATABASE_URL" not in environment, name
        assert "postgres:" not in environment["CHAMBERLAB_DATABASE_URL"].split("@")[0], name
    migration = services["migrate"]["environment"]["CHAMBERLAB_MIGRATION_DATABASE_URL"]
    assert migration.startswith("postgresql+psycopg://chamberlab_owner:")
    init = services["postgres"]["volumes"]
    assert any(v.startswith("./deploy/postgres-init.sh:/docker-entrypoint-initdb.d/") for v in init)
    script = (ROOT / "deploy" / "postgres-init.sh").read_text(encoding="utf-8")
    for role in ("chamberlab_owner", "chamberlab "):
        assert f"CREATE ROLE {role.strip()} LOGIN NOSUPERUSER" in script
    assert "ALTER DATABASE chamberlab OWNER TO chamberlab_owner" in script


def test_the_audit_key_comes_from_the_operator_too(compose: dict):
    required = re.compile(r"\$\{CHAMBERLAB_AUDIT_KEY:\?[^}]+\}")
    for name in ("migrate", "api", *WORKERS):
        assert required.fullmatch(compose["services"][name]["environment"]["CHAMBERLAB_AUDIT_KEY"])
