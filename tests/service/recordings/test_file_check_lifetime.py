"""No file reader (nor the resource tracker of their pipes) outlives the server that started
it: stopped politely (SIGTERM, SIGINT) or killed outright (SIGKILL), ``chamberlab serve``
leaves no process behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.recordings.file_check import HELPER_PROCESSES
from tests.support.leftovers import descendants, still_alive
from tests.support.services import free_port

STARTUP_TIMEOUT_S = 240.0  # a busy shared host starts the server slowly


def start_server(root: Path, **settings: str) -> tuple[subprocess.Popen[bytes], str]:
    """``chamberlab serve`` in the embedded mode under ``root``, with extra ``settings``."""
    port = free_port()
    environment = {
        **{k: v for k, v in os.environ.items() if not k.startswith("CHAMBERLAB_")},
        "CHAMBERLAB_DATABASE_URL": f"sqlite:///{root / 'chamberlab.db'}",
        "CHAMBERLAB_DATA_DIR": str(root / "data"),
        "CHAMBERLAB_SEED_DEMO": "false",
        **settings,
    }
    log = (root / "server.log").open("wb")
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port)],
        cwd=root,
        env=environment,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    log.close()
    return process, f"http://127.0.0.1:{port}"


def wait_until_up(process: subprocess.Popen[bytes], base_url: str, log: Path) -> None:
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        assert process.poll() is None, log.read_text()
        try:
            if httpx.get(f"{base_url}/login", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise AssertionError(f"the server did not answer:\n{log.read_text()}")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_no_file_reader_outlives_the_server(tmp_path: Path, signum: int):
    process, base_url = start_server(tmp_path)
    try:
        wait_until_up(process, base_url, tmp_path / "server.log")
        children = descendants(process.pid)
        # The readers, started at once, and the tracker of their pipes.
        assert len(children) >= HELPER_PROCESSES, children
        os.kill(process.pid, signum)
        process.wait(timeout=30)
        left = still_alive(children)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    for pid in left:
        os.kill(pid, signal.SIGKILL)  # ours: ended here rather than at the run's end
    assert left == [], f"outlived the server after {signal.Signals(signum).name}: {left}"
