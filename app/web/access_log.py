"""The server's access log, without query strings: a patient search (``/patients?q=…``) or
any other query may carry names, and the access log is read by whoever runs the server.
The audit trail is where a query that matters is kept."""

from __future__ import annotations

import copy
import logging
from typing import Any

from uvicorn.config import LOGGING_CONFIG

# uvicorn's access line: (client address, method, path with query, HTTP version, status).
PATH_ARG = 2


class DropQueryString(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        args = record.args
        if isinstance(args, tuple) and len(args) > PATH_ARG:
            full_path = args[PATH_ARG]
            if isinstance(full_path, str):
                path = full_path.split("?", 1)[0]
                record.args = (*args[:PATH_ARG], path, *args[PATH_ARG + 1 :])
        return True


def log_config() -> dict[str, Any]:
    """uvicorn's logging configuration with the query strings left out of the access log."""
    config: dict[str, Any] = copy.deepcopy(LOGGING_CONFIG)
    config.setdefault("filters", {})["drop_query_string"] = {"()": DropQueryString}
    config["handlers"]["access"]["filters"] = ["drop_query_string"]
    return config
