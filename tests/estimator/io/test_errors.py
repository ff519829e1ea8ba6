"""Files that cannot be read with confidence are refused, saying what is wrong and where."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.errors import RecordingError
from estimator.io import read_recording
from tests.estimator.io.signals import cells, chamber_trace, write_delimited

TRACE = chamber_trace()
HEADER = ["Time [s]", "Circumference [mm]", "Pressure [mmHg]"]


def _columns(trace=TRACE):
    return [cells(trace.t_s), cells(trace.circumference_mm), cells(trace.pressure_mmhg)]


def _refused(path, message, **options):
    with pytest.raises(RecordingError, match=message):
        read_recording(path, **options)


@pytest.mark.parametrize("content", [b"", b"  \n\n\t\n"])
def test_empty_file(tmp_path, content):
    path = tmp_path / "empty.csv"
    path.write_bytes(content)
    _refused(path, r"^empty\.csv is empty$")


def test_missing_file(tmp_path):
    _refused(tmp_path / "absent.csv", r"cannot open '.*absent\.csv': No such file")


def test_binary_file(tmp_path):
    path = tmp_path / "recording.adicht"
    path.write_bytes(bytes(range(256)) * 40)
    _refused(path, r"recording\.adicht is a binary file of unknown type, not text; accepted: CSV")


def test_legacy_excel_file(tmp_path):
    path = tmp_path / "old.xls"
    path.write_bytes(b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1" + bytes(600))
    _refused(path, r"legacy Excel \.xls file.*save it as \.xlsx or CSV")


def test_text_without_numbers_has_no_numeric_channel(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("Patient notes\nleft leg, swelling since 2019\nno measurements today\n")
    _refused(path, r"notes\.txt: no numeric channel found")


def test_unrecognised_unit_names_column_unit_and_accepted_units(tmp_path):
    names = ["Time [s]", "Circumference [mm]", "Pressure [psi]"]
    path = write_delimited(tmp_path / "r.csv", names, _columns())
    _refused(
        path,
        r"column 'Pressure \[psi\]': the pressure unit 'psi' is not recognised; "
        r"accepted pressure units: mmHg, kPa",
    )


def test_time_going_back_names_the_line_and_times(tmp_path):
    columns = _columns()
    columns[0][100], columns[0][101] = columns[0][101], columns[0][100]
    path = write_delimited(tmp_path / "r.csv", HEADER, columns)
    _refused(path, r"time goes back at line 103 \(10 s after 10\.1 s at line 102\)")


def test_duplicate_time_names_both_lines(tmp_path):
    columns = _columns()
    columns[0][51] = columns[0][50]
    path = write_delimited(tmp_path / "r.csv", HEADER, columns)
    _refused(path, r"the time 5 s appears twice \(line 52 and line 53\)")


def test_recording_shorter_than_a_cycle(tmp_path):
    path = write_delimited(tmp_path / "r.csv", HEADER, _columns(chamber_trace(duration_s=30)))
    _refused(path, r"the recording lasts 29\.9 s \(300 samples\); at least 60 s are needed")


def test_too_many_missing_values_names_channel_and_share(tmp_path):
    columns = _columns()
    for i in range(0, TRACE.t_s.size, 4):
        columns[2][i] = ""
    path = write_delimited(tmp_path / "r.csv", HEADER, columns)
    _refused(
        path,
        r"pressure \(column 'Pressure \[mmHg\]'\): 25\.0 % of the values are missing "
        r"\(500 of 2000\); at most 20 % can be repaired",
    )


def test_non_numeric_cell_names_line_and_column(tmp_path):
    columns = _columns()
    columns[1][7] = "n/a?"
    path = write_delimited(tmp_path / "r.csv", HEADER, columns, sep=";")
    _refused(path, r"line 9, column 'Circumference \[mm\]': 'n/a\?' is not a number")


def test_row_with_too_many_fields_names_its_line(tmp_path):
    columns = _columns()
    columns[2][20] += ",3.0"
    path = write_delimited(tmp_path / "r.csv", HEADER, columns)
    _refused(path, r"r\.csv, line 22: 4 fields where 3 are expected")


def test_percent_change_without_the_initial_circumference(tmp_path):
    path = write_delimited(
        tmp_path / "r.csv",
        ["Time [s]", "Circumference [%]"],
        [cells(TRACE.t_s), cells(np.zeros(TRACE.t_s.size))],
    )
    _refused(
        path,
        r"column 'Circumference \[%\]' gives the circumference as a % change, which needs the "
        r"initial circumference: give it with --circumference-mm",
    )


def test_no_circumference_column(tmp_path):
    path = write_delimited(tmp_path / "r.csv", ["Time [s]", "Volume [ml]"], _columns()[:2])
    _refused(
        path, r"no circumference column found among the columns 0: 'Time \[s\]', 1: 'Volume \[ml\]'"
    )


def test_two_pressure_columns_are_ambiguous(tmp_path):
    names = ["Time [s]", "Circumference [mm]", "Proximal pressure [mmHg]", "Distal pressure [mmHg]"]
    path = write_delimited(tmp_path / "r.csv", names, [*_columns(), cells(TRACE.pressure_mmhg)])
    _refused(path, r"several columns look like pressure: 'Proximal pressure \[mmHg\]', 'Distal")


def test_circumference_neither_absolute_nor_change(tmp_path):
    path = write_delimited(
        tmp_path / "r.csv",
        ["Time [s]", "Circumference [mm]"],
        [cells(TRACE.t_s), cells(TRACE.circumference_mm / 4)],
    )
    _refused(path, r"column 'Circumference \[mm\]': a circumference around 9\d\.\d mm is neither")


def test_change_by_name_with_absolute_values(tmp_path):
    path = write_delimited(
        tmp_path / "r.csv",
        ["Time [s]", "dC [mm]"],
        [cells(TRACE.t_s), cells(TRACE.circumference_mm)],
    )
    _refused(
        path,
        r"column 'dC \[mm\]' cannot be a change of circumference from the start: it starts at "
        r"400\.0 mm, not near 0",
    )


def test_pressure_without_a_unit(tmp_path):
    path = write_delimited(
        tmp_path / "r.csv", ["Time [s]", "Circumference [mm]", "Pressure"], _columns()
    )
    _refused(path, r"column 'Pressure' gives no pressure unit; accepted: mmHg, kPa")


def test_pressure_in_the_wrong_unit_is_impossible(tmp_path):
    names = ["Time [s]", "Circumference [mm]", "Pressure [kPa]"]
    path = write_delimited(tmp_path / "r.csv", names, _columns())
    _refused(path, r"a chamber pressure of 375 mmHg is impossible")


def test_time_unit_giving_an_impossible_sampling_rate(tmp_path):
    names = ["Time [ms]", "Circumference [mm]"]
    path = write_delimited(
        tmp_path / "r.csv",
        names,
        [cells(TRACE.t_s / 1000, digits=7), cells(TRACE.circumference_mm)],
    )
    _refused(
        path,
        r"column 'Time \[ms\]' read in ms gives 1e\+07 samples per second, outside 0\.1-10000 Hz",
    )


def test_mixed_decimal_marks(tmp_path):
    columns = [
        cells(TRACE.t_s, ","),
        cells(TRACE.circumference_mm, ","),
        cells(TRACE.pressure_mmhg),
    ]
    path = write_delimited(tmp_path / "r.csv", HEADER, columns, sep=";")
    _refused(path, r"the numbers mix decimal points \('0\.0000'\) and decimal commas")


def test_no_header_row(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text(
        "".join(
            f"{t},{c}\n"
            for t, c in zip(cells(TRACE.t_s), cells(TRACE.circumference_mm), strict=True)
        )
    )
    _refused(path, r"no header row naming the channels above the first data row \(line 1\)")


@pytest.mark.parametrize("sign", [1, -1])
def test_unitless_circumference_change_needs_the_unit(tmp_path, sign):
    change = sign * (TRACE.circumference_mm - TRACE.circumference_mm[0])
    path = write_delimited(
        tmp_path / "r.csv", ["Time [s]", "Circumference"], [cells(TRACE.t_s), cells(change)]
    )
    _refused(path, r"column 'Circumference' gives no circumference unit")


def test_unitless_time_is_not_taken_for_seconds_at_an_implausible_rate(tmp_path):
    trace = chamber_trace(rate_hz=100)
    path = write_delimited(
        tmp_path / "r.csv",
        ["Time", "Circumference [mm]"],
        [cells(trace.t_s * 1e3, digits=1), cells(trace.circumference_mm)],
    )
    _refused(
        path, r"column 'Time' read in s, assumed gives 0\.1 samples per second, outside 1-2000 Hz"
    )
