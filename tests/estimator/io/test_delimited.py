"""Delimited text exports in their usual variants come back in SI units."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.io import read_recording
from estimator.units import PA_PER_KPA, PA_PER_MMHG
from tests.estimator.io.signals import cells, chamber_trace, write_delimited

TRACE = chamber_trace()
TIME_CELLS = {
    "s": cells(TRACE.t_s),
    "ms": cells(TRACE.t_s * 1e3, digits=1),
    "min": cells(TRACE.t_s / 60, digits=8),
}


def _write(tmp_path, names, columns, **options):
    return write_delimited(tmp_path / "recording.csv", names, columns, **options)


def _assert_trace(recording, *, pressure=True, absolute=True):
    np.testing.assert_allclose(recording.t_s, TRACE.t_s, atol=1e-6)
    if absolute:
        np.testing.assert_allclose(
            recording.circumference_m, TRACE.circumference_mm * 1e-3, atol=1e-7
        )
    assert recording.circumference_is_absolute is absolute
    if pressure:
        np.testing.assert_allclose(
            recording.pressure_pa, TRACE.pressure_mmhg * PA_PER_MMHG, rtol=1e-6, atol=1e-3
        )
    else:
        assert recording.pressure_pa is None


@pytest.mark.parametrize(
    ("sep", "decimal"), [(",", "."), (";", ","), ("\t", "."), ("\t", ","), (";", ".")]
)
def test_delimiters_and_decimal_marks_are_detected(tmp_path, sep, decimal):
    path = _write(
        tmp_path,
        ["Time [s]", "Circumference [mm]", "Pressure [mmHg]"],
        [
            cells(TRACE.t_s, decimal),
            cells(TRACE.circumference_mm, decimal),
            cells(TRACE.pressure_mmhg, decimal),
        ],
        sep=sep,
    )
    recording = read_recording(path)
    _assert_trace(recording)
    assert f"decimal {decimal!r}" in recording.source
    assert recording.warnings == ()


@pytest.mark.parametrize("unit", ["s", "ms", "min"])
def test_time_units_are_converted_to_seconds(tmp_path, unit):
    path = _write(
        tmp_path,
        [f"Time ({unit})", "Circumference (mm)"],
        [TIME_CELLS[unit], cells(TRACE.circumference_mm)],
    )
    _assert_trace(read_recording(path), pressure=False)


def test_clock_time_is_read_as_seconds_since_midnight(tmp_path):
    clock = [f"10:{int(t // 60):02d}:{t % 60:06.3f}" for t in TRACE.t_s]
    path = _write(
        tmp_path, ["Zeit", "Umfang [mm]"], [clock, cells(TRACE.circumference_mm)], sep=";"
    )
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, 36000.0 + TRACE.t_s, atol=1e-6)
    assert "hh:mm:ss" in recording.source


def test_clock_passing_midnight_is_unwrapped_and_reported(tmp_path):
    seconds = 86400.0 - 100.0 + TRACE.t_s
    clock = [f"{int(s // 3600) % 24:02d}:{int(s % 3600 // 60):02d}:{s % 60:04.1f}" for s in seconds]
    path = _write(tmp_path, ["Time [hh:mm:ss]", "C [mm]"], [clock, cells(TRACE.circumference_mm)])
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, seconds, atol=1e-6)
    assert any("midnight" in warning and "line 1002" in warning for warning in recording.warnings)


@pytest.mark.parametrize(("unit", "factor"), [("mm", 1.0), ("cm", 0.1), ("m", 1e-3)])
def test_absolute_circumference_units(tmp_path, unit, factor):
    path = _write(
        tmp_path,
        ["t/s", f"girth/{unit}"],
        [TIME_CELLS["s"], cells(TRACE.circumference_mm * factor, digits=7)],
    )
    recording = read_recording(path)
    _assert_trace(recording, pressure=False)


def test_unitless_absolute_circumference_unit_is_told_from_the_values(tmp_path):
    path = _write(
        tmp_path,
        ["time_s", "circumference"],
        [TIME_CELLS["s"], cells(TRACE.circumference_mm / 10, digits=6)],
    )
    recording = read_recording(path)
    _assert_trace(recording, pressure=False)
    assert "cm, absolute, unit told from the values" in recording.source


@pytest.mark.parametrize(
    "name", ["dC [mm]", "ΔC (mm)", "Circumference change [mm]", "delta umfang mm", "C [mm]"]
)
def test_circumference_change_from_the_start(tmp_path, name):
    change = TRACE.circumference_mm - TRACE.circumference_mm[0]
    path = _write(tmp_path, ["Time [s]", name], [TIME_CELLS["s"], cells(change)])
    recording = read_recording(path)
    assert recording.circumference_is_absolute is False
    np.testing.assert_allclose(recording.circumference_m, change * 1e-3, atol=1e-7)


def test_percent_change_uses_the_initial_circumference(tmp_path):
    percent = 100 * (TRACE.circumference_mm / TRACE.circumference_mm[0] - 1)
    path = _write(tmp_path, ["Time [s]", "dC [%]"], [TIME_CELLS["s"], cells(percent, digits=6)])
    recording = read_recording(path, initial_circumference_mm=TRACE.circumference_mm[0])
    change_mm = TRACE.circumference_mm - TRACE.circumference_mm[0]
    np.testing.assert_allclose(recording.circumference_m, change_mm * 1e-3, atol=1e-7)
    assert recording.circumference_is_absolute is False


def test_kpa_pressure_and_units_row_under_the_names(tmp_path):
    path = _write(
        tmp_path,
        ["Temps", "Circonférence", "Pression"],
        [
            TIME_CELLS["s"],
            cells(TRACE.circumference_mm),
            cells(TRACE.pressure_mmhg * PA_PER_MMHG / PA_PER_KPA, digits=6),
        ],
        sep=";",
        units=["s", "mm", "kPa"],
    )
    _assert_trace(read_recording(path))


def test_metadata_lines_above_the_header_are_skipped(tmp_path):
    preamble = ["Exported by PlethyLab 2.1", "Patient: anonymous", "Date: 2026-12-13", ""]
    path = _write(
        tmp_path,
        ["Time [s]", "Strain gauge [mm]", "Cuff pressure [mmHg]"],
        [TIME_CELLS["s"], cells(TRACE.circumference_mm), cells(TRACE.pressure_mmhg)],
        preamble=preamble,
    )
    recording = read_recording(path)
    _assert_trace(recording)
    assert "header on line 5" in recording.source


@pytest.mark.parametrize("encoding", ["utf-8-sig", "latin-1", "utf-16"])
def test_text_encodings(tmp_path, encoding):
    path = _write(
        tmp_path,
        ["Zeit [s]", "Umfang [mm]", "Kammerdruck [mmHg]"],
        [TIME_CELLS["s"], cells(TRACE.circumference_mm), cells(TRACE.pressure_mmhg)],
        sep=";",
        encoding=encoding,
    )
    _assert_trace(read_recording(path))


def test_bytes_with_a_filename_read_like_the_file(tmp_path):
    path = _write(
        tmp_path,
        ["Time [s]", "C [mm]", "P [mmHg]"],
        [TIME_CELLS["s"], cells(TRACE.circumference_mm), cells(TRACE.pressure_mmhg)],
    )
    recording = read_recording(path.read_bytes(), filename="upload.csv")
    _assert_trace(recording)
    assert recording.source.startswith("upload.csv: ")


def test_columns_in_any_order_and_extra_columns_are_ignored(tmp_path):
    path = _write(
        tmp_path,
        ["Marker", "Pressure [mmHg]", "Temperature [°C]", "Circumference [mm]", "Time [s]"],
        [
            ["x"] * TRACE.t_s.size,
            cells(TRACE.pressure_mmhg),
            ["21.5"] * TRACE.t_s.size,
            cells(TRACE.circumference_mm),
            TIME_CELLS["s"],
        ],
    )
    _assert_trace(read_recording(path))


def test_unitless_time_is_assumed_in_seconds_and_said_so(tmp_path):
    path = _write(
        tmp_path, ["Time", "Circumference [mm]"], [TIME_CELLS["s"], cells(TRACE.circumference_mm)]
    )
    recording = read_recording(path)
    _assert_trace(recording, pressure=False)
    assert any("seconds were assumed" in warning for warning in recording.warnings)


def test_quoted_decimal_commas_in_a_comma_separated_file(tmp_path):
    quoted = [
        [f'"{cell}"' for cell in column]
        for column in (cells(TRACE.t_s, ","), cells(TRACE.circumference_mm, ","))
    ]
    path = _write(tmp_path, ['"Time [s]"', '"Circumference [mm]"'], quoted)
    recording = read_recording(path)
    _assert_trace(recording, pressure=False)
    assert "comma-separated, decimal ','" in recording.source


def test_date_and_time_stamps_are_seconds_since_the_first_midnight(tmp_path):
    stamps = [
        f"2026-12-13 23:59:{t:06.3f}"
        if t < 60
        else f"2026-12-14 00:{int(t // 60) - 1:02d}:{t % 60:06.3f}"
        for t in TRACE.t_s
    ]
    path = _write(
        tmp_path, ["Timestamp", "Circumference [mm]"], [stamps, cells(TRACE.circumference_mm)]
    )
    recording = read_recording(path)
    np.testing.assert_allclose(recording.t_s, 86340.0 + TRACE.t_s, atol=1e-6)
    assert recording.warnings == ()
