"""``chamberlab create-user``: the first admin, and any account, from the command line."""

from __future__ import annotations

import argparse
import getpass
import sys

from app.core.errors import ConfigurationError, DomainError
from app.identity.roles import Role

USER_ERRORS: tuple[type[Exception], ...] = (ConfigurationError, DomainError, ValueError)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "create-user",
        help="create a user account (e.g. the first admin)",
        description="Create a user. The password is asked for, or read from stdin.",
    )
    parser.add_argument(
        "--role",
        dest="roles",
        action="append",
        required=True,
        choices=[role.value for role in Role],
        help="a role to grant; repeat for several (an admin sees identifying fields only "
        "when also clinician or therapist). A clinical role is granted at once only while no "
        "clinician exists (the first accounts); after that a clinician confirms it",
    )
    parser.add_argument("--email", required=True)
    parser.add_argument("--name", required=True)
    parser.add_argument(
        "--password-stdin", action="store_true", help="read the password from standard input"
    )
    parser.set_defaults(handler=create_user_command)


def read_password(from_stdin: bool) -> str:
    if from_stdin:
        return sys.stdin.readline().rstrip("\r\n")
    password = getpass.getpass("Password: ")
    if getpass.getpass("Repeat password: ") != password:
        raise ValueError("the two passwords differ")
    return password


def create_user_command(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from app.core.config import get_settings
    from app.core.db import session_factory
    from app.core.migrate import prepare_database
    from app.core.validation import validation_problems
    from app.identity.schemas import UserCreate
    from app.identity.service import create_user

    settings = get_settings()
    try:
        data = UserCreate(
            email=args.email,
            name=args.name,
            roles=args.roles,
            password=read_password(args.password_stdin),
        )
    except ValidationError as error:
        raise ValueError(validation_problems(error, whole="user")) from None
    prepare_database(settings)
    with session_factory(settings.database_url)() as session:
        user = create_user(session=session, data=data, actor=None)
    held = ", ".join(sorted(user.roles)) or "none"
    print(f"created user {user.id} <{user.email}> with roles {held}")
    if user.proposed_roles:
        waiting = ", ".join(sorted(user.proposed_roles))
        print(f"waiting for a clinician's confirmation: {waiting} (on their account page)")
    return 0
