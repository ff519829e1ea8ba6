"""Reading an uploaded file to check it, in a helper process below the web server's priority.

An upload is refused at once when its file cannot be read, so the server reads
every file it accepts: about 17 ms of processor for 15 minutes at 100 Hz, mostly
inside the parser, which holds the interpreter lock while it runs. In the server
process that time is taken from every page being served; in a helper process of
lower priority (``niceness``) the pages go first, and the lock is never held by a
parser. The helper also keeps a pathological file from the server: a reader that
dies is replaced and the file refused, and one that hangs is stopped after
``CHECK_TIMEOUT_S``.

One helper pool per server process, started on first use and shared by every app
the process builds (tests build many).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from app.recordings.reader import read_file
from estimator.errors import EstimatorError

HELPER_PROCESSES = 1
HELPER_NICENESS = 10
# Far beyond any real file (an hour at 1 kHz reads in about 2 s); a hung parser is stopped.
CHECK_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class FileSummary:
    """What the recording row keeps of a file that reads."""

    samples: int
    duration_s: float
    sampling_hz: float
    has_pressure: bool
    warnings: tuple[str, ...]


class UnreadableFileError(ValueError):
    """The file cannot be read as a recording; the message says why, in words."""


def summarise(
    data: bytes,
    filename: str,
    column_map: str | None,
    initial_circumference_mm: float | None,
) -> FileSummary | str:
    """Read the file as the analysis will; its summary, or why it cannot be read.

    Runs in the helper: it returns the refusal instead of raising it, so that nothing
    but plain values crosses back to the server.
    """
    try:
        recording = read_file(
            data,
            filename=filename,
            column_map=column_map,
            initial_circumference_mm=initial_circumference_mm,
        )
    except (EstimatorError, ValueError) as error:
        return str(error)
    return FileSummary(
        samples=recording.samples,
        duration_s=recording.duration_s,
        sampling_hz=recording.sampling_hz,
        has_pressure=recording.pressure_pa is not None,
        warnings=tuple(recording.warnings),
    )


def helper_failure(error: Exception) -> str:
    if isinstance(error, FutureTimeout):
        return (
            f"reading the file took longer than {CHECK_TIMEOUT_S:.0f} s and was stopped; "
            "it does not look like a chamber-test export"
        )
    return (
        "the file reader stopped while reading this file (out of memory or a malformed "
        "file); it does not look like a chamber-test export"
    )


def _lower_priority(niceness: int) -> None:
    os.nice(niceness)


class FileChecker:
    """The helper pool; ``check`` reads a file in it and raises UnreadableFileError."""

    def __init__(self, processes: int = HELPER_PROCESSES, niceness: int = HELPER_NICENESS):
        self.processes = processes
        self.niceness = niceness
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()

    def _current_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                # A fresh interpreter, not a fork: the server has threads and open connections.
                self._pool = ProcessPoolExecutor(
                    max_workers=self.processes,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_lower_priority,
                    initargs=(self.niceness,),
                )
            return self._pool

    def _replace(self, broken: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is broken:
                self._pool = None
        for process in list(getattr(broken, "_processes", {}).values()):
            process.kill()  # a hung reader does not stop for shutdown()
        broken.shutdown(wait=False, cancel_futures=True)

    def check(
        self,
        data: bytes,
        *,
        filename: str,
        column_map: str | None,
        initial_circumference_mm: float | None,
    ) -> FileSummary:
        # Once more on a fresh pool when the first went wrong: the reader may have been
        # stopped by another file, queued ahead of this one.
        for last_try in (False, True):
            pool = self._current_pool()
            future = pool.submit(summarise, data, filename, column_map, initial_circumference_mm)
            try:
                outcome = future.result(timeout=CHECK_TIMEOUT_S)
            except (FutureTimeout, BrokenProcessPool) as error:
                self._replace(pool)
                if last_try:
                    raise UnreadableFileError(helper_failure(error)) from None
                continue
            if isinstance(outcome, str):
                raise UnreadableFileError(outcome)
            return outcome
        raise AssertionError("unreachable")

    def start(self) -> None:
        """Start the helper now and let it import the reader, rather than on the first
        upload (a second of processor, which twenty uploads at once would wait for).
        Not waited for: the server opens its port meanwhile (a first check queues behind)."""
        self._current_pool().submit(summarise, b"", "warm-up.csv", None, None)

    def close(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


FILE_CHECKER = FileChecker()
