"""Recordings longer than any chamber test are refused before they are parsed whole."""

from __future__ import annotations

from pathlib import Path

import pytest

from estimator.errors import RecordingError
from estimator.io import limits, read_recording
from tests.estimator.io.signals import cells, chamber_trace, write_delimited, write_xlsx

TRACE = chamber_trace(duration_s=200.0, rate_hz=10.0)


def test_a_text_file_promising_too_many_lines_is_refused_from_its_size(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(limits, "MAX_SAMPLES", 500)
    path = write_delimited(
        tmp_path / "long.csv",
        ["time (s)", "circumference (mm)"],
        [cells(TRACE.t_s), cells(TRACE.circumference_mm)],
    )
    with pytest.raises(RecordingError, match=r"long\.csv: about [\d,]+ rows; .* at most 500"):
        read_recording(path)


def test_a_parsed_table_longer_than_a_test_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(limits, "MAX_SAMPLES", 1_500)  # under the 2,000 rows, over the estimate
    monkeypatch.setattr(limits, "ESTIMATE_MARGIN", 10.0)
    path = write_delimited(
        tmp_path / "long.csv",
        ["time (s)", "circumference (mm)"],
        [cells(TRACE.t_s), cells(TRACE.circumference_mm)],
    )
    with pytest.raises(RecordingError, match=r"long\.csv: 2,000 rows; .* at most 1,500"):
        read_recording(path)


def test_a_sheet_is_read_only_as_far_as_a_test_can_reach(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(limits, "MAX_SAMPLES", 1_000)
    rows = [("Time (s)", "Circumference (mm)")]
    rows += list(zip(TRACE.t_s.tolist(), TRACE.circumference_mm.tolist(), strict=True))
    path = write_xlsx(tmp_path / "long.xlsx", rows)
    with pytest.raises(RecordingError, match=r"long\.xlsx: [\d,]+ rows; .* at most 1,000"):
        read_recording(path)


def test_a_recording_within_the_limit_is_read(tmp_path: Path) -> None:
    path = write_delimited(
        tmp_path / "ok.csv",
        ["time (s)", "circumference (mm)"],
        [cells(TRACE.t_s), cells(TRACE.circumference_mm)],
    )
    assert read_recording(path).t_s.size == TRACE.t_s.size
