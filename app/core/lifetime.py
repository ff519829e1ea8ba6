"""Child processes that die with their parent: no helper outlives the process that started it.

A parent killed outright (SIGKILL, a crash, the out-of-memory killer) runs no clean-up,
and its children are handed to init and live on, holding memory, database connections
and queue messages. ``die_with_parent`` in the child closes that gap two ways: the
kernel's parent-death signal (Linux ``prctl(PR_SET_PDEATHSIG)``), and a thread that
watches the parent's pid, for other systems and for children whose parent-death
signal cannot be used (the signal follows the parent *thread* that started the child,
and a web server's worker threads come and go).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1
PARENT_POLL_S = 0.5


def set_parent_death_signal(signum: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``signum`` to this process when its parent dies (Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    return int(libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0)) == 0


def watch_parent(parent_pid: int, poll_s: float = PARENT_POLL_S) -> threading.Thread:
    """A daemon thread that ends this process at once when ``parent_pid`` is no longer its
    parent (the parent died and the process was handed to init or a subreaper)."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            threading.Event().wait(poll_s)
        os._exit(1)  # no clean-up: what it would clean belonged to the dead parent

    thread = threading.Thread(target=watch, name="chamberlab-parent-watch", daemon=True)
    thread.start()
    return thread


def die_with_parent(parent_pid: int, *, death_signal: bool = True) -> None:
    """End this process when ``parent_pid`` dies; ``death_signal`` only when the child was
    started by the parent's main thread (see the module's docstring)."""
    if death_signal:
        set_parent_death_signal()
    if os.getppid() != parent_pid:  # died before the signal was armed
        os._exit(1)
    watch_parent(parent_pid)
