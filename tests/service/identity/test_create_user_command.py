"""``chamberlab create-user``: the first admin from the command line."""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import uuid
from collections.abc import Iterator

import pytest

from app.cli import main
from app.core.config import get_settings
from app.core.db import session_factory
from app.core.errors import DomainError
from app.core.security import verify_password
from app.identity import commands
from app.identity.service import find_user_by_email


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="chamberlab")
    commands.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.handler(args)


@pytest.fixture
def database(postgres_url: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", postgres_url)
    get_settings.cache_clear()
    yield postgres_url
    get_settings.cache_clear()


@pytest.fixture
def fresh_database(sqlite_url: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """A new installation's database: no user yet."""
    monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", sqlite_url)
    get_settings.cache_clear()
    yield sqlite_url
    get_settings.cache_clear()


def test_creates_an_admin_with_a_password_from_stdin(
    fresh_database: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    database = fresh_database
    monkeypatch.setattr("sys.stdin", io.StringIO("first admin password\n"))
    argv = [
        "create-user",
        "--role",
        "admin",
        "--role",
        "clinician",
        "--email",
        "Head@Clinic.Example",
        "--name",
        "Head of Clinic",
        "--password-stdin",
    ]
    assert run(argv) == 0
    assert "head@clinic.example" in capsys.readouterr().out
    with session_factory(database)() as session:
        user = find_user_by_email(session=session, email="head@clinic.example")
        assert user is not None
        assert {r.value for r in user.roles} == {"admin", "clinician"}  # the bootstrap
        assert verify_password("first admin password", user.password_hash)
        assert not user.password_must_change  # chosen by its owner, not by an admin


def test_once_a_clinician_exists_a_clinical_role_from_the_command_line_is_only_proposed(
    fresh_database: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for email in ("ana@clinic.example", "ben@clinic.example"):
        monkeypatch.setattr("sys.stdin", io.StringIO("first admin password\n"))
        argv = ["create-user", "--role", "clinician", "--email", email, "--name", "C"]
        assert run([*argv, "--password-stdin"]) == 0
    assert "waiting for a clinician's confirmation: clinician" in capsys.readouterr().out
    with session_factory(fresh_database)() as session:
        first = find_user_by_email(session=session, email="ana@clinic.example")
        second = find_user_by_email(session=session, email="ben@clinic.example")
        assert first is not None and second is not None
        assert {r.value for r in first.roles} == {"clinician"}
        assert not second.roles
        assert {r.value for r in second.proposed_roles} == {"clinician"}


def test_the_prompt_asks_twice_and_refuses_a_mismatch(
    database: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    answers = iter(["one long password", "another password"])
    monkeypatch.setattr("getpass.getpass", lambda prompt: next(answers))
    argv = ["create-user", "--role", "therapist", "--email", "t@clinic.example", "--name", "T"]
    with pytest.raises(ValueError, match="differ"):
        run(argv)


@pytest.mark.parametrize(
    ("password", "message"),
    [("short", "at least 12 characters"), ("password1234", "too common"), ("x" * 2000, "at most")],
)
def test_a_weak_password_is_refused(
    password: str, message: str, database: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO(password + "\n"))
    argv = [
        "create-user",
        "--role",
        "admin",
        "--email",
        "w@clinic.example",
        "--name",
        "W",
        "--password-stdin",
    ]
    with pytest.raises((ValueError, DomainError), match=message):
        run(argv)


def test_an_unknown_role_is_a_usage_error() -> None:
    with pytest.raises(SystemExit):
        run(["create-user", "--role", "superuser", "--email", "x@y.z", "--name", "X"])


def test_the_chamberlab_command_reports_a_duplicate_in_one_line(
    database: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "create-user",
        "--role",
        "clinician",
        "--email",
        f"dup-{uuid.uuid4().hex[:8]}@c.test",
        "--name",
        "D",
        "--password-stdin",
    ]
    monkeypatch.setattr("sys.stdin", io.StringIO("a long enough password\n"))
    assert main(argv) == 0
    monkeypatch.setattr("sys.stdin", io.StringIO("a long enough password\n"))
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("chamberlab create-user: error: a user with e-mail")
    assert "\n" not in error


def test_the_service_commands_register_without_loading_the_web_or_database_stack() -> None:
    """``chamberlab --help`` and ``chamberlab analyze`` must not pay for SQLAlchemy or FastAPI."""
    probe = (
        "import sys, app.commands, app.identity.commands; "
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'sqlalchemy', 'fastapi', 'pydantic', 'celery', 'uvicorn', 'alembic'})))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.split()
    assert loaded == []
