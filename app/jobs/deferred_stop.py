"""Hold off a stop signal while a finished result is being stored and reported.

Celery cancels a running task with SIGTERM when the broker connection drops, and
a prefork pool child dies of it at once. Arriving just after the result's commit,
it would leave a stored result that the worker never reported (no "succeeded"
line, no return value). Blocking the signal for the store-and-report step makes
the stop wait for it: the pending signal is delivered, and acts as before, as
soon as the block ends. The wait is bounded by the store's database retries.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

DEFERRED_SIGNALS = frozenset({signal.SIGTERM, signal.SIGINT})


@contextmanager
def stop_deferred() -> Iterator[None]:
    """Block SIGTERM and SIGINT in the main thread for the block's duration.

    Only the main thread matters: Python runs signal handlers there, and a pool
    child runs its task there. In another thread (the in-process dispatcher) this
    does nothing, so a server's own shutdown is never held up by it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, DEFERRED_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
