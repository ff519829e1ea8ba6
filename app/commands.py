"""``chamberlab serve`` and ``chamberlab migrate`` (``chamberlab worker`` is the worker's,
in ``worker/commands.py``).

The embedded default (SQLite, no Redis) needs only ``serve``: it builds its
database and runs analyses in-process. Production runs ``migrate`` once per
release, then ``serve`` and one or more ``worker`` processes.
"""

from __future__ import annotations

import argparse
import logging
import socket
import threading
import time
from collections.abc import Callable

from app.core.errors import ConfigurationError

USER_ERRORS: tuple[type[Exception], ...] = (ConfigurationError,)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000

logger = logging.getLogger("chamberlab.serve")


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    serve = subparsers.add_parser(
        "serve",
        help="start the web service (embedded: SQLite and in-process analyses)",
        description="Start the API. Without CHAMBERLAB_REDIS_URL analyses run in this "
        "process; on SQLite the database is migrated (and the demo clinic seeded) at start.",
    )
    serve.add_argument("--host", default=DEFAULT_HOST)
    serve.add_argument("--port", type=int, default=DEFAULT_PORT)
    serve.add_argument(
        "--workers",
        type=int,
        default=1,
        help="server processes (default 1); more than one needs CHAMBERLAB_REDIS_URL, "
        "since without a broker the analyses run inside the one server process",
    )
    serve.set_defaults(handler=serve_command)

    migrate = subparsers.add_parser(
        "migrate",
        help="bring the database schema up to date (production's explicit step)",
    )
    migrate.set_defaults(handler=migrate_command)


def migrate_command(_args: argparse.Namespace) -> int:
    from app.core.config import get_settings
    from app.core.migrate import migrate_settings

    settings = get_settings()
    role = migrate_settings(settings)
    print("database schema is up to date")
    if role is not None:
        print(f"the runtime role {role} may read and add to the audit trail, never change it")
    elif not settings.is_sqlite:
        print(
            "note: the service and the migrations use one database role, so that role owns "
            "the audit trail; set CHAMBERLAB_MIGRATION_DATABASE_URL to an owner role"
        )
    return 0


def step(message: str) -> None:
    """One line of the start's progress, shown at once (the first start takes a while)."""
    print(f"chamberlab: {message}", flush=True)


def banner(host: str, port: int) -> str:
    return f"chamberlab serving on http://{host}:{port}  (API docs: /api/v1/docs)"


def port_answers(host: str, port: int) -> bool:
    """Whether something accepts connections on ``host:port`` (all addresses: loopback)."""
    address = "127.0.0.1" if host in ("0.0.0.0", "") else "::1" if host == "::" else host
    try:
        with socket.create_connection((address, port), timeout=0.5):
            return True
    except OSError:
        return False


def announce_when_listening(
    host: str,
    port: int,
    listening: Callable[[], bool],
    stopped: Callable[[], bool],
    then: Callable[[], object] | None = None,
) -> threading.Thread:
    """Print the banner from a thread once ``listening()`` holds, so that the address is
    shown only when it answers (nothing if the server stops first); then run ``then``."""

    def wait() -> None:
        while not stopped():
            if listening():
                print(banner(host, port), flush=True)
                if then is not None:
                    then()
                return
            time.sleep(0.05)

    thread = threading.Thread(target=wait, name="chamberlab-banner", daemon=True)
    thread.start()
    return thread


def serve_command(args: argparse.Namespace) -> int:
    step("loading")
    import uvicorn

    from app.analysis.job import ANALYSIS_JOB
    from app.core.config import get_settings
    from app.core.migrate import prepare_database
    from app.demo.seed import (
        demo_patients_pending,
        print_demo_credentials,
        seed_demo_patients,
        seed_demo_users,
    )
    from app.jobs.dispatcher import app_dispatcher
    from app.main import SERVER_FACTORY, server_app
    from app.web.access_log import log_config

    settings = get_settings()
    if args.workers < 1:
        raise ConfigurationError("--workers must be at least 1")
    if args.workers > 1 and settings.redis_url is None:
        raise ConfigurationError(
            "--workers above 1 needs CHAMBERLAB_REDIS_URL: without a broker the analyses run "
            "inside the one server process"
        )
    step("migrating the database" if settings.is_sqlite else "checking the database schema")
    prepare_database(settings)
    if args.workers > 1:
        step(f"starting {args.workers} server processes")
        done = threading.Event()
        announce_when_listening(
            args.host, args.port, lambda: port_answers(args.host, args.port), done.is_set
        )
        # Each process builds its own app from the environment's settings.
        try:
            uvicorn.run(
                SERVER_FACTORY,
                factory=True,
                host=args.host,
                port=args.port,
                workers=args.workers,
                log_level="info",
                log_config=log_config(),
            )
        finally:
            done.set()
        return 0
    step("building the application")
    app = server_app(settings)
    dispatcher = app_dispatcher(app)
    if settings.seeds_demo_clinic:
        seed_demo_users(settings)
        print_demo_credentials()
    server = uvicorn.Server(
        uvicorn.Config(
            app, host=args.host, port=args.port, log_level="info", log_config=log_config()
        )
    )

    def seed_in_background() -> None:
        # Synthesising the recordings takes seconds: the server answers meanwhile.
        step("seeding the demo clinic's patients and recordings (in the background, once)")
        try:
            run_ids = seed_demo_patients(settings)
        except Exception:
            if server.should_exit:
                step("the demo clinic's seeding stopped with the server; it goes on next start")
            else:
                logger.exception("the demo clinic could not be seeded")
            return
        dispatcher.dispatch(ANALYSIS_JOB, run_ids)
        step(f"demo clinic seeded: its {len(run_ids)} recordings are being analysed")

    step(f"starting the server on {args.host}:{args.port}")
    announce_when_listening(
        args.host,
        args.port,
        lambda: server.started,
        lambda: server.should_exit,
        then=seed_in_background
        if settings.seeds_demo_clinic and demo_patients_pending(settings)
        else None,
    )
    try:
        server.run()
    finally:
        dispatcher.stop()
    return 0
