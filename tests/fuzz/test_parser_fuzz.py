"""Hostile and malformed files: the reader refuses cleanly or returns a valid recording.

Never an unhandled exception, never longer than a few seconds, never more than
1 GB. Random bytes and mutations of valid CSV, LabChart and .xlsx files run
in-process under hypothesis; the zip bomb and the 10-million-line CSV run in a
child process under a hard memory cap (tests/fuzz/probe.py).
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from estimator.errors import EstimatorError
from estimator.io import read_recording
from estimator.recording import Recording
from tests.estimator.io.signals import (
    cells,
    chamber_trace,
    labchart_block,
    write_xlsx,
    write_zip_bomb,
)

MAX_SECONDS = 5.0
MEMORY_CAP_MB = 1024
SUFFIXES = (".csv", ".tsv", ".txt", ".xlsx", ".dat", "")

TRACE = chamber_trace(duration_s=200.0, rate_hz=10.0, pulse_mm=0.1)


def csv_bytes() -> bytes:
    rows = zip(
        cells(TRACE.t_s), cells(TRACE.circumference_mm), cells(TRACE.pressure_mmhg), strict=True
    )
    lines = ["Time (s),Circumference (mm),Pressure (mmHg)", *(",".join(r) for r in rows)]
    return ("\n".join(lines) + "\n").encode()


def labchart_bytes() -> bytes:
    columns = [cells(TRACE.circumference_mm, ","), cells(TRACE.pressure_mmhg, ",")]
    lines = labchart_block(["Circumference", "Pressure"], ["mm", "mmHg"], columns, interval_s=0.1)
    return ("\n".join(lines) + "\n").encode()


def xlsx_bytes(tmp: Path) -> bytes:
    rows = [("Time (s)", "Circumference (mm)", "Pressure (mmHg)")]
    columns = (TRACE.t_s, TRACE.circumference_mm, TRACE.pressure_mmhg)
    rows += list(zip(*(column.tolist() for column in columns), strict=True))
    return write_xlsx(tmp / "valid.xlsx", rows).read_bytes()


def read_outcome(data: bytes, filename: str) -> Recording | EstimatorError:
    """The reader's answer, timed: a recording or the estimator's own refusal, nothing else."""
    start = time.perf_counter()
    try:
        outcome: Recording | EstimatorError = read_recording(data, filename=filename)
    except EstimatorError as refusal:
        outcome = refusal
    elapsed = time.perf_counter() - start
    assert elapsed < MAX_SECONDS, f"{filename}: {elapsed:.1f} s"
    if isinstance(outcome, Recording):
        assert_valid(outcome)
    else:
        assert str(outcome).strip(), "a refusal must say why"
    return outcome


def assert_valid(recording: Recording) -> None:
    """What every accepted recording promises: finite SI samples on an increasing time axis."""
    assert recording.t_s.size >= 2
    assert np.all(np.isfinite(recording.t_s)) and np.all(np.diff(recording.t_s) > 0)
    assert recording.circumference_m.shape == recording.t_s.shape
    assert np.all(np.isfinite(recording.circumference_m))
    if recording.pressure_pa is not None:
        assert recording.pressure_pa.shape == recording.t_s.shape
        assert np.all(np.isfinite(recording.pressure_pa))


@st.composite
def mutated(draw: st.DrawFn, original: bytes) -> bytes:
    """``original`` with a few byte-level edits: overwrite, insert, delete, truncate, repeat."""
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 6))):
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        edit = draw(st.sampled_from(("overwrite", "insert", "delete", "truncate", "repeat")))
        chunk = draw(st.binary(min_size=1, max_size=16))
        if edit == "overwrite":
            data[at : at + len(chunk)] = chunk
        elif edit == "insert":
            data[at:at] = chunk
        elif edit == "delete":
            del data[at : at + draw(st.integers(1, 64))]
        elif edit == "truncate":
            del data[at:]
        else:
            span = bytes(data[at : at + draw(st.integers(1, 200))])
            data[at:at] = span * draw(st.integers(1, 20))
    return bytes(data)


FUZZ = settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow], deadline=None)


@FUZZ
@given(data=st.binary(max_size=4096), suffix=st.sampled_from(SUFFIXES))
def test_random_bytes_are_refused_or_read(data: bytes, suffix: str) -> None:
    read_outcome(data, f"random{suffix}")


@FUZZ
@given(data=mutated(csv_bytes()), suffix=st.sampled_from((".csv", ".txt", ".xlsx")))
def test_mutated_csv_is_refused_or_read(data: bytes, suffix: str) -> None:
    read_outcome(data, f"mutated{suffix}")


@FUZZ
@given(data=mutated(labchart_bytes()))
def test_mutated_labchart_text_is_refused_or_read(data: bytes) -> None:
    read_outcome(data, "mutated.txt")


@pytest.fixture(scope="module")
def valid_xlsx(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return xlsx_bytes(tmp_path_factory.mktemp("xlsx"))


def test_the_unmutated_files_are_read(valid_xlsx: bytes) -> None:
    for data, name in ((csv_bytes(), "v.csv"), (labchart_bytes(), "v.txt"), (valid_xlsx, "v.xlsx")):
        assert isinstance(read_outcome(data, name), Recording), name


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(seed=st.randoms(use_true_random=False), edits=st.integers(1, 4))
def test_mutated_xlsx_bytes_and_sheet_xml_are_refused_or_read(
    valid_xlsx: bytes, seed, edits: int
) -> None:
    raw = bytearray(valid_xlsx)
    for _ in range(edits):
        raw[seed.randrange(len(raw))] = seed.randrange(256)
    read_outcome(bytes(raw), "bytes.xlsx")
    # The same, inside the sheet XML of an otherwise valid archive (so the zip opens).
    rebuilt = io.BytesIO()
    with (
        zipfile.ZipFile(io.BytesIO(valid_xlsx)) as source,
        zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as target,
    ):
        for member in source.infolist():
            content = bytearray(source.read(member))
            if member.filename.endswith("sheet1.xml"):
                for _ in range(edits):
                    at = seed.randrange(len(content))
                    content[at : at + seed.randrange(1, 40)] = bytes([seed.randrange(256)])
            target.writestr(member, bytes(content))
    read_outcome(rebuilt.getvalue(), "sheet.xlsx")


def probe(path: Path) -> dict[str, object]:
    """Read ``path`` in a child process capped at 1 GB of address space."""
    environment = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    start = time.perf_counter()
    answer = subprocess.run(
        [sys.executable, "-m", "tests.fuzz.probe", str(path), str(MEMORY_CAP_MB)],
        capture_output=True,
        text=True,
        timeout=60,
        env=environment,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert answer.returncode == 0, answer.stderr
    report = json.loads(answer.stdout.strip().splitlines()[-1])
    report["seconds"] = time.perf_counter() - start
    return report


def test_a_zip_bomb_disguised_as_xlsx_is_refused(tmp_path: Path) -> None:
    report = probe(write_zip_bomb(tmp_path / "results.xlsx"))
    assert report["outcome"] == "refused", report
    assert "zip bomb" in str(report["message"])


def test_a_deflate_bomb_with_honest_sizes_is_refused_within_the_memory_cap(tmp_path: Path) -> None:
    """2 GB of one repeated row deflates to a few MB; it must not be inflated into memory."""
    path = tmp_path / "export.xlsx"
    row = b'<row><c t="n"><v>1</v></c><c t="n"><v>2</v></c></row>'
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as archive:
        archive.writestr("xl/workbook.xml", "<workbook/>")
        with archive.open("xl/worksheets/sheet1.xml", "w", force_zip64=True) as sheet:
            block = row * (1024 * 1024 // len(row))
            for _ in range(2048):
                sheet.write(block)
    assert path.stat().st_size < 20 * 1024**2
    report = probe(path)
    assert report["outcome"] == "refused", report
    assert report["peak_mb"] < MEMORY_CAP_MB


@pytest.mark.slow
def test_a_ten_million_line_csv_is_refused_or_read_within_time_and_memory(tmp_path: Path) -> None:
    path = tmp_path / "huge.csv"
    with path.open("w") as handle:
        handle.write("time_s,circumference_mm\n")
        for start in range(0, 10_000_000, 1_000_000):  # in slices: the test's memory stays small
            t_s = np.arange(start, start + 1_000_000) / 100.0
            handle.write("".join(f"{t:.2f},400.0\n" for t in t_s.tolist()))
    report = probe(path)
    assert report["outcome"] in {"refused", "recording"}, report
    assert report["peak_mb"] < MEMORY_CAP_MB, report
    assert report["seconds"] < MAX_SECONDS + 3, report  # + the child's start-up
