"""LabChart text exports: header blocks, interval-only time, '*' gaps, several blocks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.errors import RecordingError
from estimator.io import read_recording
from estimator.units import PA_PER_MMHG
from tests.estimator.io.signals import cells, chamber_trace, labchart_block

TRACE = chamber_trace()
TITLES = ("Circumference", "Chamber pressure")
UNITS = ("mm", "mmHg")


def _columns(trace=TRACE, decimal="."):
    return [cells(trace.circumference_mm, decimal), cells(trace.pressure_mmhg, decimal)]


def _write(tmp_path, lines, name="export.txt"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_block_with_a_time_column(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(), interval_s=0.1, time_cells=cells(TRACE.t_s))
    recording = read_recording(_write(tmp_path, lines))
    np.testing.assert_allclose(recording.t_s, TRACE.t_s, atol=1e-9)
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-7)
    np.testing.assert_allclose(recording.pressure_pa, TRACE.pressure_mmhg * PA_PER_MMHG, atol=1e-3)
    assert recording.source.startswith("export.txt: LabChart text export (1 block")
    assert recording.warnings == ()


def test_time_from_the_interval_alone_with_decimal_commas(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(decimal=","), interval_s=0.1)
    lines[0] = "Interval=\t0,1 s"
    recording = read_recording(_write(tmp_path, lines))
    np.testing.assert_allclose(recording.t_s, TRACE.t_s, atol=1e-9)
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-7)
    assert "Interval= 0.1 s" in recording.source


def test_star_cells_are_missing_samples_that_get_interpolated(tmp_path):
    columns = _columns()
    columns[0][500] = "*"
    lines = labchart_block(TITLES, UNITS, columns, interval_s=0.1, time_cells=cells(TRACE.t_s))
    recording = read_recording(_write(tmp_path, lines))
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-6)
    assert any("1 missing samples" in warning for warning in recording.warnings)


def test_comments_appended_to_rows_are_ignored(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(), interval_s=0.1, time_cells=cells(TRACE.t_s))
    lines[300] += "\t#1 inflate 50 mmHg"
    recording = read_recording(_write(tmp_path, lines))
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-7)


def _two_blocks(second_day_offset_s: float | None):
    first = chamber_trace(duration_s=100)
    second = chamber_trace(duration_s=100)
    day = 46000.25
    days = (
        (day, day + second_day_offset_s / 86400)
        if second_day_offset_s is not None
        else (None, None)
    )
    lines = []
    for trace, excel_day in zip((first, second), days, strict=True):
        lines += labchart_block(
            TITLES,
            UNITS,
            _columns(trace),
            interval_s=0.1,
            excel_day=excel_day,
            time_cells=cells(trace.t_s),
        )
    return lines


def test_blocks_are_placed_at_their_start_times(tmp_path):
    recording = read_recording(_write(tmp_path, _two_blocks(second_day_offset_s=130.0)))
    expected = np.concatenate((np.arange(1000) * 0.1, 130.0 + np.arange(1000) * 0.1))
    np.testing.assert_allclose(recording.t_s, expected, atol=1e-3)
    (warning,) = recording.warnings
    assert "2 LabChart blocks" in warning and "ExcelDateTime=" in warning and "130.00 s" in warning


def test_blocks_hours_apart_keep_their_pause(tmp_path):
    recording = read_recording(_write(tmp_path, _two_blocks(second_day_offset_s=36000.0)))
    assert recording.t_s[1000] == pytest.approx(36000.0, abs=1e-3)
    assert recording.sampling_hz == pytest.approx(10.0)


def test_blocks_without_start_times_are_butted_one_interval_apart(tmp_path):
    recording = read_recording(_write(tmp_path, _two_blocks(second_day_offset_s=None)))
    np.testing.assert_allclose(recording.t_s, np.arange(2000) * 0.1, atol=1e-9)
    (warning,) = recording.warnings
    assert "end to end" in warning and "100.00 s" in warning


def test_blocks_overlapping_by_their_start_times_are_refused(tmp_path):
    with pytest.raises(RecordingError, match=r"block 2 starts at 50\.00 s .* before block 1 ends"):
        read_recording(_write(tmp_path, _two_blocks(second_day_offset_s=50.0)))


def test_blocks_with_other_channels_cannot_be_joined(tmp_path):
    lines = _two_blocks(second_day_offset_s=None)
    second_header = [i for i, line in enumerate(lines) if line.startswith("Interval=")][1]
    lines[second_header + 3] = "ChannelTitle=\tCircumference\tDistal pressure"
    with pytest.raises(
        RecordingError, match=rf"block 2 \(header at line {second_header + 1}\) has other channels"
    ):
        read_recording(_write(tmp_path, lines))


def test_first_row_with_the_wrong_field_count_names_the_block(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(), interval_s=0.1, time_cells=cells(TRACE.t_s))
    lines[8] += "\t1.0"
    with pytest.raises(RecordingError, match=r"block 1 \(line 9\): data rows have 4 fields"):
        read_recording(_write(tmp_path, lines))


def test_later_row_with_too_many_fields_names_its_line(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(), interval_s=0.1, time_cells=cells(TRACE.t_s))
    lines[9] += "\t1.0\t2.0"
    with pytest.raises(RecordingError, match=r"export\.txt, line 10: 5 fields"):
        read_recording(_write(tmp_path, lines))


def test_error_in_a_later_block_names_its_line_in_the_file(tmp_path):
    lines = _two_blocks(second_day_offset_s=None)
    second_data = [i for i, line in enumerate(lines) if line.startswith("BottomValue=")][1] + 1
    lines[second_data + 7] = lines[second_data + 7].replace("400.0000", "4OO.0000", 1)
    with pytest.raises(RecordingError, match=rf"line {second_data + 8}, column 'Circumference'"):
        read_recording(_write(tmp_path, lines))


def test_interval_in_milliseconds(tmp_path):
    lines = labchart_block(TITLES, UNITS, _columns(), interval_s=0.1)
    lines[0] = "Interval=\t100 ms"
    recording = read_recording(_write(tmp_path, lines))
    np.testing.assert_allclose(recording.t_s, TRACE.t_s, atol=1e-9)


@settings(max_examples=25)
@given(
    n_blocks=st.integers(1, 3),
    decimal=st.sampled_from([".", ","]),
    with_time=st.booleans(),
    with_starts=st.booleans(),
    pause_s=st.floats(1.0, 100.0),
    gaps=st.sets(st.integers(10, 590), max_size=3),
)
def test_labchart_exports_round_trip(n_blocks, decimal, with_time, with_starts, pause_s, gaps):
    trace = chamber_trace(duration_s=61.0, rate_hz=10.0)
    lines, expected = [], []
    for k in range(n_blocks):
        columns = _columns(trace, decimal)
        for i in gaps:
            columns[0][i] = "*"
        start_s = k * (61.0 + pause_s)
        lines += labchart_block(
            TITLES,
            UNITS,
            columns,
            interval_s=0.1,
            excel_day=46000.0 + start_s / 86400 if with_starts else None,
            time_cells=cells(trace.t_s, decimal) if with_time else None,
        )
        expected.append(trace.t_s + (start_s if with_starts else k * 61.0))
    if decimal == ",":
        lines = [line.replace("0.1 s", "0,1 s") for line in lines]
    recording = read_recording("\n".join(lines).encode(), filename="export.txt")
    np.testing.assert_allclose(recording.t_s, np.concatenate(expected), atol=2e-3)
    truth = np.tile(trace.circumference_mm * 1e-3, n_blocks)
    np.testing.assert_allclose(recording.circumference_m, truth, atol=1e-6)
    assert len([w for w in recording.warnings if "joined" in w]) == int(n_blocks > 1)
