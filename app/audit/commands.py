"""``chamberlab audit verify``: walk the audit trail's hash chain and name its first break."""

from __future__ import annotations

import argparse

USER_ERRORS: tuple[type[Exception], ...] = ()

EXIT_BROKEN = 1


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    audit = subparsers.add_parser("audit", help="check the audit trail")
    actions = audit.add_subparsers(dest="audit_command", required=True, metavar="ACTION")
    verify = actions.add_parser(
        "verify",
        help="check every audit row against the hash chain (exit 1 at the first break)",
        description="Recompute the HMAC chain of the audit trail with CHAMBERLAB_AUDIT_KEY. "
        "Exit 0 with the number of rows when it is intact; exit 1 naming the first row that "
        "was changed, removed around or slipped in.",
    )
    verify.set_defaults(handler=verify_command)


def verify_command(_args: argparse.Namespace) -> int:
    from app.audit.chain import audit_key, verify_chain
    from app.core.config import get_settings
    from app.core.db import get_engine

    settings = get_settings()
    with get_engine(settings.database_url).connect() as connection:
        report = verify_chain(connection, audit_key(settings))
    older = f"; {report.before_chain} older rows precede the chain" if report.before_chain else ""
    if not report.intact:
        print(
            f"audit trail BROKEN at row {report.broken_at}: {report.problem} "
            f"({report.checked} rows before it are intact{older})"
        )
        return EXIT_BROKEN
    print(f"audit trail intact: {report.checked} rows, chain head {report.head}{older}")
    return 0
