"""The first ``make run``: its steps are printed, and the address only once it answers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.services import free_port, port_open

REPO = Path(__file__).resolve().parents[3]
CHAMBERLAB = Path(sys.executable).parent / "chamberlab"


def test_make_run_passes_port_and_host_to_serve() -> None:
    shown = subprocess.run(
        ["make", "-n", "run", "PORT=8100", "HOST=0.0.0.0"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "chamberlab serve --host 0.0.0.0 --port 8100" in shown
    default = subprocess.run(
        ["make", "-n", "run"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout
    assert "chamberlab serve --host 127.0.0.1 --port 8000" in default


@pytest.mark.slow
def test_the_first_start_prints_its_steps_and_the_address_once_it_answers(
    tmp_path: Path,
) -> None:
    port = free_port()
    env = {
        **os.environ,
        "CHAMBERLAB_DATABASE_URL": f"sqlite:///{tmp_path / 'chamberlab.db'}",
        "CHAMBERLAB_DATA_DIR": str(tmp_path / "data"),
        "PYTHONUNBUFFERED": "1",
    }
    env.pop("CHAMBERLAB_REDIS_URL", None)
    server = subprocess.Popen(
        [str(CHAMBERLAB), "serve", "--port", str(port)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    lines: list[str] = []
    try:
        assert server.stdout is not None
        deadline = time.monotonic() + 120
        for line in server.stdout:
            lines.append(line.strip())
            if "serving on" in line:
                # Printed only once the port takes connections.
                assert port_open("127.0.0.1", port, timeout_s=1.0)
                break
            assert time.monotonic() < deadline, lines
        for line in server.stdout:  # the seeding goes on after the banner
            lines.append(line.strip())
            if "demo clinic seeded" in line:
                break
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=60)
    banner = f"chamberlab serving on http://127.0.0.1:{port}  (API docs: /api/v1/docs)"
    order = [
        "chamberlab: loading",
        "chamberlab: migrating the database",
        "chamberlab: building the application",
        "Demo clinic users (embedded mode only; these passwords are public):",
        f"chamberlab: starting the server on 127.0.0.1:{port}",
        banner,
        "chamberlab: seeding the demo clinic's patients and recordings (in the background, once)",
        "chamberlab: demo clinic seeded: its 12 recordings are being analysed",
    ]
    assert [line for line in lines if line in order] == order
    assert (tmp_path / "data" / "demo-clinic-seeded").exists()
