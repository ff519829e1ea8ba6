"""The access log of ``chamberlab serve`` leaves out query strings (patient searches)."""

from __future__ import annotations

import logging
import logging.config

import pytest

from app.web.access_log import log_config


def test_the_access_log_keeps_the_path_and_drops_the_query(
    capsys: pytest.CaptureFixture[str],
) -> None:
    logging.config.dictConfig(log_config())
    try:
        # The very call uvicorn's HTTP protocols make for every answer.
        logging.getLogger("uvicorn.access").info(
            '%s - "%s %s HTTP/%s" %d',
            "127.0.0.1:50000",
            "GET",
            "/patients?q=Alice%20Example",
            "1.1",
            200,
        )
        line = capsys.readouterr().out
    finally:
        logging.config.dictConfig({"version": 1, "disable_existing_loggers": False})
    assert '"GET /patients HTTP/1.1" 200' in line
    assert "Alice" not in line and "q=" not in line
