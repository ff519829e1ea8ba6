"""Processes a test run started that are still alive at its end.

Every process the run starts inherits its environment, so the run marks its
environment with an id of its own; a process that carries the mark once the run is
over (a server, a worker, a helper the code under test failed to end) outlived it.
"""

from __future__ import annotations

import os
import time
import uuid
from pathlib import Path

RUN_MARK = "CHAMBERLAB_TEST_RUN_ID"
SETTLE_S = 10.0


def mark_run() -> str:
    """Mark this run's environment (inherited by every process it starts); the mark."""
    mark = os.environ.setdefault(RUN_MARK, uuid.uuid4().hex)
    return f"{RUN_MARK}={mark}"


def _alive_with(entry: bytes, pid: int) -> bool:
    proc = Path(f"/proc/{pid}")
    try:
        if proc.joinpath("stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
            return False  # dead, waiting to be reaped
        return entry in proc.joinpath("environ").read_bytes().split(b"\0")
    except (OSError, IndexError):
        return False


def marked_processes(mark: str) -> dict[int, str]:
    """The live processes other than this one carrying ``mark``, with their command lines."""
    entry = mark.encode()
    found = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        if _is_own_resource_tracker(int(proc.name)):
            continue
        if _alive_with(entry, int(proc.name)):
            try:
                command = proc.joinpath("cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            found[int(proc.name)] = command.decode(errors="replace").strip()
    return found


def _is_own_resource_tracker(pid: int) -> bool:
    """multiprocessing's resource tracker of this very process: it ends when this one does
    (it waits for its parent's pipe to close), so it cannot outlive the run."""
    fields = _stat_fields(pid)
    if fields is None or int(fields[1]) != os.getpid():
        return False
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"multiprocessing.resource_tracker" in command


def survivors(mark: str, settle_s: float = SETTLE_S) -> dict[int, str]:
    """What still carries ``mark`` after ``settle_s`` for processes that are ending."""
    deadline = time.monotonic() + settle_s
    while (left := marked_processes(mark)) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _stat_fields(pid: int) -> list[str] | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def descendants(root: int) -> dict[int, str]:
    """The live processes below ``root`` (children, theirs, ...), with their start times
    (so that a reused pid is not taken for a survivor)."""
    parents: dict[int, int] = {}
    starts: dict[int, str] = {}
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit() and (fields := _stat_fields(int(proc.name))) and fields[0] != "Z":
            parents[int(proc.name)], starts[int(proc.name)] = int(fields[1]), fields[19]
    found: dict[int, str] = {}
    frontier = [root]
    while frontier:
        parent = frontier.pop()
        for pid, ppid in parents.items():
            if ppid == parent and pid not in found:
                found[pid] = starts[pid]
                frontier.append(pid)
    return found


def still_alive(processes: dict[int, str], settle_s: float = SETTLE_S) -> list[int]:
    """Those of ``processes`` (pid: start time) still alive after up to ``settle_s``."""
    deadline = time.monotonic() + settle_s
    while True:
        alive = [
            pid
            for pid, start in processes.items()
            if (fields := _stat_fields(pid)) and fields[0] != "Z" and fields[19] == start
        ]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)
