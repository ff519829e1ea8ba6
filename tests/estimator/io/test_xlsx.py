"""Excel workbooks: the first sheet under a header row; zip bombs refused unopened."""

from __future__ import annotations

import datetime as dt
import zipfile

import numpy as np
import pytest

from estimator.errors import RecordingError
from estimator.io import read_recording
from estimator.units import PA_PER_MMHG
from tests.estimator.io.signals import chamber_trace, write_xlsx, write_zip_bomb

TRACE = chamber_trace()


def _rows(trace=TRACE):
    return [
        (float(t), float(c), float(p))
        for t, c, p in zip(trace.t_s, trace.circumference_mm, trace.pressure_mmhg, strict=True)
    ]


def test_first_sheet_with_a_header_row(tmp_path):
    path = write_xlsx(
        tmp_path / "r.xlsx",
        [("Recording 12",), ("Time [s]", "Circumference [cm]", "Pressure [mmHg]")]
        + [(t, c / 10, p) for t, c, p in _rows()],
    )
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, TRACE.t_s)
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3)
    np.testing.assert_allclose(recording.pressure_pa, TRACE.pressure_mmhg * PA_PER_MMHG)
    assert "Excel workbook (sheet 'Sheet', header on row 2)" in recording.source


def test_time_of_day_cells(tmp_path):
    start = dt.datetime(2026, 12, 13, 9, 30)
    rows = [((start + dt.timedelta(seconds=float(t))).time(), c, p) for t, c, p in _rows()]
    path = write_xlsx(tmp_path / "r.xlsx", [("Uhrzeit", "Umfang (mm)", "Druck (mmHg)"), *rows])
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, 9.5 * 3600 + TRACE.t_s, atol=1e-3)


def test_bytes_upload_and_empty_cells(tmp_path):
    rows = _rows()
    rows[40] = (rows[40][0], None, rows[40][2])
    path = write_xlsx(tmp_path / "r.xlsx", [("t (s)", "C (mm)", "P (mmHg)"), *rows])
    recording = read_recording(path.read_bytes(), filename="upload.xlsx")
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-9)
    assert any("1 missing samples" in warning for warning in recording.warnings)


def test_text_in_a_numeric_cell_names_the_sheet_row(tmp_path):
    rows = _rows()
    rows[10] = (rows[10][0], "bad", rows[10][2])
    path = write_xlsx(tmp_path / "r.xlsx", [("t (s)", "C (mm)", "P (mmHg)"), *rows])
    with pytest.raises(RecordingError, match=r"row 12, column 'C \(mm\)': 'bad' is not a number"):
        read_recording(path)


def test_zip_bomb_is_refused_from_its_declared_size(tmp_path):
    path = write_zip_bomb(tmp_path / "bomb.xlsx")
    with pytest.raises(RecordingError, match=r"declares 3840 MB .* possible zip bomb"):
        read_recording(path)


def test_zip_that_is_not_a_workbook(tmp_path):
    path = tmp_path / "data.xlsx"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data.csv", "t,c\n")
    with pytest.raises(RecordingError, match=r"zip archive but not an Excel \.xlsx workbook"):
        read_recording(path)


def test_damaged_workbook_is_a_recording_error(tmp_path):
    path = write_xlsx(tmp_path / "r.xlsx", [("t (s)", "C (mm)"), *[(t, c) for t, c, _ in _rows()]])
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 200] = bytes(200)
    with pytest.raises(RecordingError, match=r"r\.xlsx"):
        read_recording(bytes(data), filename="r.xlsx")


def test_date_time_cells(tmp_path):
    start = dt.datetime(2026, 12, 13, 23, 59)
    rows = [(start + dt.timedelta(seconds=float(t)), c) for t, c, _ in _rows()]
    path = write_xlsx(tmp_path / "r.xlsx", [("Time", "Circumference [mm]"), *rows])
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, 86340.0 + TRACE.t_s, atol=1e-3)
