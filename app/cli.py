"""The ``chamberlab`` command line.

Each library contributes its own sub-commands through a ``register(subparsers)``
function and names the exceptions that mean "your input is unusable" in
``USER_ERRORS``; those end with exit code 2 and a one-line message, never a
traceback. Modules are imported here, but each keeps its heavy imports inside
its handlers so that ``chamberlab analyze`` does not load the web stack.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from app import commands as service_commands
from app.audit import commands as audit_commands
from app.backup import commands as backup_commands
from app.identity import commands as user_commands
from estimator import cli as estimator_cli
from simulator import cli as simulator_cli
from worker import commands as worker_commands

# The command line is the one part of app that names the worker: it offers every command.
COMMAND_MODULES = (
    estimator_cli,
    simulator_cli,
    user_commands,
    service_commands,
    worker_commands,
    backup_commands,
    audit_commands,
)

EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="chamberlab",
        description="Tissue shear modulus and permeability from pneumatic chamber tests.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    user_errors = tuple(e for module in COMMAND_MODULES for e in module.USER_ERRORS)
    try:
        return int(args.handler(args) or 0)
    except user_errors as error:
        print(f"chamberlab {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"chamberlab {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
