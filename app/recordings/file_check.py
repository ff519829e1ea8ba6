"""Reading an uploaded file to check it, in helper processes below the web server's priority.

An upload is refused at once when its file cannot be read, so the server reads
every file it accepts: about 17 ms of processor for 15 minutes at 100 Hz, mostly
inside the parser, which holds the interpreter lock while it runs. In the server
process that time is taken from every page being served; in a helper process of
lower priority (``niceness``) the pages go first, and the lock is never held by a
parser.

A few readers (``upload_check_processes``) each read one file at a time, so a slow
file holds only its own reader: one that takes longer than the per-file limit
(``upload_check_time_limit_s``) is stopped and replaced and its file refused with a
422, and one that dies (out of memory, a parser crash) is replaced and its file
refused; the other uploads are read meanwhile by the other readers. A reader ends
with the server, however the server ends (``app/core/lifetime.py``).

One set of readers per server process, started on first use and shared by every app
the process builds (tests build many).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

from app.core.lifetime import die_with_parent
from app.recordings.reader import read_file
from estimator.errors import EstimatorError

HELPER_PROCESSES = 2
HELPER_NICENESS = 10
# An hour at 1 kHz as CSV reads in about 2 s; a file that takes this long is refused.
CHECK_TIMEOUT_S = 20.0
TOO_LONG = "this file takes too long to read here; export it as CSV"
STOP_TIMEOUT_S = 5.0
# A new reader imports the reader's libraries before it is ready (seconds on a busy host).
START_TIMEOUT_S = 120.0
READY = "ready"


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


def too_long(time_limit_s: float) -> str:
    return f"{TOO_LONG} (reading it took longer than {time_limit_s:g} s and was stopped)"


DIED = (
    "the file reader stopped while reading this file (out of memory or a malformed "
    "file); it does not look like a chamber-test export"
)


def serve(connection: Connection, niceness: int, server_pid: int) -> None:
    """A reader's loop: one file in, its summary (or refusal) out, until the server goes."""
    # Started by whichever server thread needed it, so the parent-death signal (which
    # follows that thread) cannot be used: the reader watches the server's pid instead.
    die_with_parent(server_pid, death_signal=False)
    os.nice(niceness)
    connection.send(READY)  # imported and ready: a file's time limit starts from here
    while True:
        try:
            request = connection.recv()
        except (EOFError, OSError):
            return  # the server closed its end
        connection.send(summarise(*request))


class Reader:
    """One helper process and the pipe to it."""

    def __init__(self, niceness: int) -> None:
        context = multiprocessing.get_context("spawn")  # not a fork: the server has threads
        self.connection, child_end = context.Pipe()
        self.process: BaseProcess = context.Process(
            target=serve, args=(child_end, niceness, os.getpid()), daemon=True
        )
        self.process.start()
        child_end.close()
        if not (self.connection.poll(START_TIMEOUT_S) and self.connection.recv() == READY):
            self.stop()
            raise EOFError("the file reader did not start")

    @property
    def pid(self) -> int | None:
        return self.process.pid

    def read(self, request: tuple[object, ...], time_limit_s: float) -> FileSummary | str:
        """The reader's answer; TimeoutError past the limit, EOFError if the reader died."""
        self.connection.send(request)
        if not self.connection.poll(time_limit_s):
            raise TimeoutError
        answer: FileSummary | str = self.connection.recv()
        return answer

    def stop(self) -> None:
        self.connection.close()
        self.process.kill()  # a reader busy with a file does not stop for a polite request
        self.process.join(STOP_TIMEOUT_S)


class FileChecker:
    """The readers; ``check`` reads a file in one of them and raises UnreadableFileError."""

    def __init__(
        self,
        processes: int = HELPER_PROCESSES,
        niceness: int = HELPER_NICENESS,
        time_limit_s: float = CHECK_TIMEOUT_S,
    ):
        self.processes = processes
        self.niceness = niceness
        self.time_limit_s = time_limit_s
        self._lock = threading.Lock()
        self._free = threading.Condition(self._lock)
        self._idle: list[Reader] = []
        self._busy = 0

    def configure(self, *, processes: int, time_limit_s: float) -> None:
        """Apply the settings (the readers beyond ``processes`` end when next idle)."""
        with self._lock:
            self.processes, self.time_limit_s = processes, time_limit_s
            self._free.notify_all()

    def pids(self) -> list[int]:
        """The idle readers' process ids."""
        with self._lock:
            return [reader.pid for reader in self._idle if reader.pid is not None]

    def _take(self) -> Reader:
        """An idle reader, a new one, or the first to come free when all are busy."""
        with self._free:
            while self._busy >= self.processes:
                self._free.wait()
            self._busy += 1
            while self._idle:
                reader = self._idle.pop()
                if reader.process.is_alive():
                    return reader
                reader.connection.close()  # died while idle (killed)
        try:
            return Reader(self.niceness)
        except BaseException:
            self._give_back(None)
            raise

    def _give_back(self, reader: Reader | None) -> None:
        surplus = None
        with self._free:
            self._busy -= 1
            if reader is not None:
                if self._busy + len(self._idle) < self.processes:
                    self._idle.append(reader)
                else:
                    surplus = reader
            self._free.notify()
        if surplus is not None:
            surplus.stop()

    def check(
        self,
        data: bytes,
        *,
        filename: str,
        column_map: str | None,
        initial_circumference_mm: float | None,
    ) -> FileSummary:
        request = (data, filename, column_map, initial_circumference_mm)
        # Once more on a fresh reader when the first died: it may have been killed before
        # this file reached it; a file that kills its reader kills the second one too.
        for last_try in (False, True):
            try:
                outcome = self._read(request)
            except (EOFError, OSError):
                if last_try:
                    raise UnreadableFileError(DIED) from None
                continue
            if isinstance(outcome, str):
                raise UnreadableFileError(outcome)
            return outcome
        raise AssertionError("unreachable")

    def _read(self, request: tuple[object, ...]) -> FileSummary | str:
        """One reader's answer; a reader that fails is stopped and not given back."""
        reader = self._take()
        time_limit_s = self.time_limit_s
        try:
            outcome = reader.read(request, time_limit_s)
        except TimeoutError:
            reader.stop()
            self._give_back(None)
            raise UnreadableFileError(too_long(time_limit_s)) from None
        except BaseException:
            reader.stop()
            self._give_back(None)
            raise
        self._give_back(reader)
        return outcome

    def start(self) -> None:
        """Start the readers now and let them import the reader, rather than on the first
        uploads (a second of processor each, which twenty uploads at once would wait for).
        Not waited for: the server opens its port meanwhile (a first check queues behind)."""
        with self._lock:
            missing = self.processes - self._busy - len(self._idle)
        for _ in range(max(missing, 0)):
            threading.Thread(
                target=self._warm_up, name="chamberlab-file-check-warm-up", daemon=True
            ).start()

    def _warm_up(self) -> None:
        # The empty file is refused, as it should be: the reader is ready.
        with contextlib.suppress(UnreadableFileError):
            self.check(b"", filename="warm-up.csv", column_map=None, initial_circumference_mm=None)

    def close(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, []
        for reader in idle:
            reader.stop()


FILE_CHECKER = FileChecker()
