"""ColumnMapping: parsed from --map text, and overriding detection when it guesses wrong."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.errors import RecordingError
from estimator.io import ColumnMapping, read_recording
from estimator.io.channels import channels_named, says_change
from estimator.io.header import split_header
from tests.estimator.io.signals import cells, chamber_trace, write_delimited

TRACE = chamber_trace()


def test_parse_the_cli_text():
    mapping = ColumnMapping.parse("time=Zeit:s,circumference=Umfang:mm,pressure=Druck:mmHg")
    assert mapping == ColumnMapping(
        time="Zeit",
        circumference="Umfang",
        pressure="Druck",
        time_unit="s",
        circumference_unit="mm",
        pressure_unit="mmHg",
    )


def test_parse_indices_clock_units_kinds_and_unit_only_items():
    mapping = ColumnMapping.parse("time=0:hh:mm:ss, circumference=2:CM:change, pressure=:kpa")
    assert mapping == ColumnMapping(
        time=0,
        circumference=2,
        time_unit="hh:mm:ss",
        circumference_unit="cm",
        circumference_kind="change",
        pressure_unit="kPa",
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the mapping is empty"),
        ("time", "is not channel=column"),
        ("heart=3", "is not channel=column"),
        ("time=a,time=b", "gives the time channel twice"),
    ],
)
def test_parse_rejects_bad_text(text, message):
    with pytest.raises(RecordingError, match=message):
        ColumnMapping.parse(text)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("time_unit", "hours", "time unit 'hours' is not recognised; accepted: s, ms, min"),
        ("pressure_unit", "psi", "pressure unit 'psi' is not recognised; accepted: mmHg, kPa"),
        ("circumference_kind", "relative", "accepted: absolute, change"),
        ("time", -1, "must be 0 or more"),
    ],
)
def test_constructor_rejects_bad_values(field, value, message):
    with pytest.raises(RecordingError, match=message):
        ColumnMapping(**{field: value})


def _unnamed_file(tmp_path):
    return write_delimited(
        tmp_path / "plain.csv",
        ["A", "B", "C"],
        [
            cells(TRACE.pressure_mmhg),
            cells(TRACE.t_s * 1e3, digits=1),
            cells(TRACE.circumference_mm),
        ],
    )


def test_mapping_names_columns_detection_cannot_recognise(tmp_path):
    path = _unnamed_file(tmp_path)
    mapping = ColumnMapping.parse("time=B:ms,circumference=c:mm,pressure=A:mmHg")
    recording = read_recording(path, mapping=mapping)
    np.testing.assert_allclose(recording.t_s, TRACE.t_s, atol=1e-9)
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3)
    assert "time = 'B' (ms)" in recording.source


def test_mapping_by_position_reads_a_file_without_header(tmp_path):
    path = tmp_path / "noheader.txt"
    rows = zip(cells(TRACE.t_s), cells(TRACE.circumference_mm), strict=True)
    path.write_text("".join(f"{t}\t{c}\n" for t, c in rows))
    recording = read_recording(
        path, mapping=ColumnMapping(time=0, circumference=1, time_unit="s", circumference_unit="mm")
    )
    np.testing.assert_allclose(recording.circumference_m, TRACE.circumference_mm * 1e-3)


def test_mapping_overrides_the_unit_and_kind_in_the_name(tmp_path):
    change_cm = (TRACE.circumference_mm - TRACE.circumference_mm[0]) / 10
    path = write_delimited(
        tmp_path / "r.csv",
        ["Time [s]", "Circumference [mm]"],
        [cells(TRACE.t_s), cells(change_cm, digits=6)],
    )
    mapping = ColumnMapping(circumference_unit="cm", circumference_kind="change")
    recording = read_recording(path, mapping=mapping)
    np.testing.assert_allclose(recording.circumference_m, change_cm * 1e-2, atol=1e-9)
    assert recording.circumference_is_absolute is False


def test_mapping_to_a_missing_column_lists_the_columns(tmp_path):
    with pytest.raises(
        RecordingError,
        match=r"'Zeit', which is not in the file; the columns are 0: 'A', 1: 'B', 2: 'C'",
    ):
        read_recording(_unnamed_file(tmp_path), mapping=ColumnMapping(time="Zeit"))


def test_mapping_index_out_of_range(tmp_path):
    with pytest.raises(RecordingError, match="column 7, but the file has only 3 columns"):
        read_recording(_unnamed_file(tmp_path), mapping=ColumnMapping(time=7))


@pytest.mark.parametrize(
    ("name", "channel", "unit"),
    [
        ("Time [s]", "time", "s"),
        ("t/s", "time", "s"),
        ("Zeit (min)", "time", "min"),
        ("temps_ms", "time", "ms"),
        ("Uhrzeit", "time", None),
        ("Circumference [mm]", "circumference", "mm"),
        ("circ cm", "circumference", "cm"),
        ("Strain gauge (mm)", "circumference", "mm"),
        ("Girth", "circumference", None),
        ("Beinumfang [cm]", "circumference", "cm"),
        ("dC%", "circumference", "%"),
        ("Chamber pressure [mmHg]", "pressure", "mmHg"),
        ("Cuff (kPa)", "pressure", "kPa"),
        ("Kammerdruck mm Hg", "pressure", "mm Hg"),
        ("P", "pressure", None),
        ("Temperature [°C]", None, "°C"),
        ("Marker", None, None),
    ],
)
def test_header_names_are_recognised(name, channel, unit):
    header = split_header(name)
    assert header.unit == unit
    assert channels_named(header.label) == ({channel} if channel else set())


@pytest.mark.parametrize(
    ("label", "change"),
    [
        ("dC", True),
        ("ΔC", True),
        ("Δ circumference", True),
        ("Circumference change", True),
        ("delta umfang", True),
        ("Circumference", False),
        ("C", False),
        ("Strain gauge", False),
    ],
)
def test_change_is_told_from_the_name(label, change):
    assert says_change(label) is change
