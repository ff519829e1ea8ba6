"""``chamberlab serve`` and ``chamberlab migrate`` (``chamberlab worker`` is the worker's,
in ``worker/commands.py``).

The embedded default (SQLite, no Redis) needs only ``serve``: it builds its
database and runs analyses in-process. Production runs ``migrate`` once per
release, then ``serve`` and one or more ``worker`` processes.
"""

from __future__ import annotations

import argparse

from app.core.errors import ConfigurationError

USER_ERRORS: tuple[type[Exception], ...] = (ConfigurationError,)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000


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
    from app.core.migrate import ensure_sqlite_directory, upgrade_database

    settings = get_settings()
    ensure_sqlite_directory(settings.database_url)
    upgrade_database(settings.database_url)
    print("database schema is up to date")
    return 0


def serve_command(args: argparse.Namespace) -> int:
    import uvicorn

    from app.analysis.job import ANALYSIS_JOB
    from app.core.config import get_settings
    from app.core.migrate import prepare_database
    from app.demo.seed import print_demo_credentials, seed_demo_clinic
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
    prepare_database(settings)
    print(f"chamberlab serving on http://{args.host}:{args.port}  (API docs: /api/v1/docs)")
    if args.workers > 1:
        # Each process builds its own app from the environment's settings.
        uvicorn.run(
            SERVER_FACTORY,
            factory=True,
            host=args.host,
            port=args.port,
            workers=args.workers,
            log_level="info",
            log_config=log_config(),
        )
        return 0
    app = server_app(settings)
    dispatcher = app_dispatcher(app)
    if settings.seeds_demo_clinic:
        dispatcher.dispatch(ANALYSIS_JOB, seed_demo_clinic(settings))
        print_demo_credentials()
    try:
        uvicorn.run(app, host=args.host, port=args.port, log_level="info", log_config=log_config())
    finally:
        dispatcher.stop()
    return 0
