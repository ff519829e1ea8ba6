"""A stop that arrives while a result is stored and reported waits for both, then acts."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

from app.jobs.deferred_stop import DEFERRED_SIGNALS, stop_deferred

# A pool child as Celery leaves it: SIGTERM at its default action, which kills at once.
CHILD = """
import os, signal, sys
from app.jobs.deferred_stop import stop_deferred
signal.signal(signal.SIGTERM, signal.SIG_DFL)
out = open(sys.argv[1], "w", buffering=1)
with stop_deferred():
    os.kill(os.getpid(), signal.SIGTERM)  # the cancel, just after the commit
    out.write("stored\\n")
    out.write("reported\\n")
out.write("went on after the stop\\n")
"""


def test_a_stop_during_the_store_is_delivered_after_the_report(tmp_path: Path) -> None:
    marks = tmp_path / "marks.txt"
    child = subprocess.run([sys.executable, "-c", CHILD, str(marks)], timeout=60)
    assert child.returncode == -signal.SIGTERM, "the stop still ends the process"
    assert marks.read_text().splitlines() == ["stored", "reported"]


def test_the_signal_mask_is_restored_after_the_block() -> None:
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    with stop_deferred():
        inside = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    after = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    assert inside >= DEFERRED_SIGNALS
    assert after == before


def test_outside_the_main_thread_nothing_is_blocked() -> None:
    seen: list[set[signal.Signals]] = []

    def job() -> None:
        with stop_deferred():
            seen.append(signal.pthread_sigmask(signal.SIG_BLOCK, set()))

    thread = threading.Thread(target=job)
    thread.start()
    thread.join()
    assert not DEFERRED_SIGNALS & seen[0]
