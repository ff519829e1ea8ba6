"""The first start of the embedded default: from launch to the port answering.

    .venv/bin/python -m benchmarks.first_start [--runs 1]

Each run starts ``chamberlab serve`` in a new empty directory (so the database is
migrated and the demo clinic seeded, as at a newcomer's first ``make run``), prints
every line the server prints with the seconds since launch, and the time until the
port accepted a connection and until ``/api/v1/docs`` answered; then the server is
stopped. A second start on the same directory (nothing to migrate or seed) is timed
beside it, so that the ratio shows what the first start's own work costs.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from tests.support.services import free_port, port_open

CHAMBERLAB = Path(sys.executable).parent / "chamberlab"
TIMEOUT_S = 120.0


def cpu_seconds(pid: int) -> float:
    """Processor time the process has used so far (user + system; Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def timed_start(directory: Path, label: str, *, first: bool) -> tuple[float, float, float]:
    """Launch, wait for the port and the docs page; (port s, docs s, processor s until the
    port answered: what the wall time would be on an idle machine). Stops the server
    (after the first start, once the demo clinic's seeding in the background is done)."""
    seeded = threading.Event()
    port = free_port()
    env = {
        **os.environ,
        "CHAMBERLAB_DATABASE_URL": f"sqlite:///{directory / 'chamberlab.db'}",
        "CHAMBERLAB_DATA_DIR": str(directory / "data"),
        "PYTHONUNBUFFERED": "1",
    }
    env.pop("CHAMBERLAB_REDIS_URL", None)
    command = [str(CHAMBERLAB), "serve", "--port", str(port)]
    print(f"\n[{label}] {' '.join(command)}  (in {directory})")
    started = time.perf_counter()
    server = subprocess.Popen(
        command,
        cwd=directory,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )

    def echo() -> None:
        assert server.stdout is not None
        for line in server.stdout:
            print(f"  {time.perf_counter() - started:6.2f} s | {line.rstrip()}")
            if "demo clinic seeded" in line or ("serving on" in line and not first):
                seeded.set()

    reader = threading.Thread(target=echo, daemon=True)
    reader.start()
    try:
        while not port_open("127.0.0.1", port, timeout_s=0.2):
            if server.poll() is not None or time.perf_counter() - started > TIMEOUT_S:
                raise SystemExit(f"the server did not open port {port}")
            time.sleep(0.02)
        port_s = time.perf_counter() - started
        cpu_s = cpu_seconds(server.pid)
        httpx.get(f"http://127.0.0.1:{port}/api/v1/docs", timeout=30).raise_for_status()
        docs_s = time.perf_counter() - started
        # Let the background seeding finish, so that the next start finds the demo whole.
        seeded.wait(timeout=TIMEOUT_S)
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        reader.join(timeout=5)
    return port_s, docs_s, cpu_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1)
    args = parser.parse_args()
    rows = []
    for run in range(args.runs):
        with tempfile.TemporaryDirectory(prefix="chamberlab-first-start-") as name:
            directory = Path(name)
            first = timed_start(directory, f"run {run + 1}: first start", first=True)
            again = timed_start(directory, f"run {run + 1}: second start", first=False)
            rows.append((first, again))
    print("\nlaunch → port answers / → /api/v1/docs answers, and the processor time the server")
    print("used until its port answered (seconds; the wall time is longer on a busy machine)")
    for number, (first, again) in enumerate(rows, 1):
        print(
            f"  run {number}: first start {first[0]:5.2f} / {first[1]:5.2f} (cpu {first[2]:4.2f})"
            f"   second start {again[0]:5.2f} / {again[1]:5.2f} (cpu {again[2]:4.2f})"
            f"   first ÷ second {first[0] / again[0]:4.2f}"
        )
    print(f"  load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
