"""Uploaded files are read in a helper process of lower priority, as the analysis reads them."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.recordings import file_check
from app.recordings.file_check import FileChecker, FileSummary, UnreadableFileError, summarise
from estimator.errors import EstimatorError
from estimator.io import read_recording

BAD_CSV = b"time_s,circumference_mm\n0.0,565.1\n0.1,not a number\n"


@pytest.fixture
def checker() -> Iterator[FileChecker]:
    checker = FileChecker()
    yield checker
    checker.close()


def niceness(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[16])


def helper_pids(checker: FileChecker) -> list[int]:
    return checker.pids()


def test_a_file_reads_in_the_helper_as_in_the_analysis(checker: FileChecker, fast_csv: bytes):
    summary = checker.check(
        fast_csv, filename="recording.csv", column_map=None, initial_circumference_mm=None
    )
    recording = read_recording(fast_csv, filename="recording.csv")
    assert summary == FileSummary(
        samples=recording.samples,
        duration_s=recording.duration_s,
        sampling_hz=recording.sampling_hz,
        has_pressure=recording.pressure_pa is not None,
        warnings=tuple(recording.warnings),
    )
    (pid,) = helper_pids(checker)
    assert pid != os.getpid()
    assert niceness(pid) == niceness(os.getpid()) + file_check.HELPER_NICENESS


def test_a_bad_file_is_refused_with_the_readers_own_words(checker: FileChecker):
    with pytest.raises(EstimatorError) as direct:
        read_recording(BAD_CSV, filename="bad.csv")
    with pytest.raises(UnreadableFileError) as refused:
        checker.check(BAD_CSV, filename="bad.csv", column_map=None, initial_circumference_mm=None)
    assert str(refused.value) == str(direct.value)


def test_a_reader_that_dies_is_replaced(checker: FileChecker, fast_csv: bytes):
    checker.check(fast_csv, filename="a.csv", column_map=None, initial_circumference_mm=None)
    (first,) = helper_pids(checker)
    os.kill(first, 9)
    summary = checker.check(
        fast_csv, filename="a.csv", column_map=None, initial_circumference_mm=None
    )
    assert summary.samples > 0
    assert helper_pids(checker) != [first]


def test_a_reader_that_takes_too_long_is_stopped(checker: FileChecker, fast_csv: bytes):
    checker.configure(processes=checker.processes, time_limit_s=0.001)
    with pytest.raises(UnreadableFileError, match="takes too long to read here; export it as CSV"):
        checker.check(fast_csv, filename="a.csv", column_map=None, initial_circumference_mm=None)
    checker.configure(processes=checker.processes, time_limit_s=file_check.CHECK_TIMEOUT_S)
    assert (
        checker.check(
            fast_csv, filename="a.csv", column_map=None, initial_circumference_mm=None
        ).samples
        > 0
    )


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=2000), column_map=st.none() | st.text(max_size=40))
def test_any_bytes_give_a_summary_or_a_reason(data: bytes, column_map: str | None):
    outcome = summarise(data, "upload.csv", column_map, None)
    assert isinstance(outcome, FileSummary) or (isinstance(outcome, str) and outcome)
