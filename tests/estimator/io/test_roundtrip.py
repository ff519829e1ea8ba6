"""Property tests: any supported spelling of a known signal reads back in SI, and no input
whatsoever makes the reader fail with anything but RecordingError."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.errors import RecordingError
from estimator.io import read_recording
from estimator.recording import Recording
from estimator.units import PA_PER_KPA, PA_PER_MMHG
from tests.estimator.io.signals import cells, chamber_trace, labchart_block, write_xlsx

TIME_NAMES = ("Time", "time", "t", "Zeit", "temps")
ABSOLUTE_NAMES = ("Circumference", "circ", "Umfang", "girth", "Strain gauge", "C")
CHANGE_NAMES = ("dC", "ΔC", "Circumference change", "delta umfang")
PRESSURE_NAMES = ("Pressure", "Cuff", "Chamber pressure", "Druck", "P")
UNIT_STYLES = ("{} [{}]", "{} ({})", "{}/{}", "{}_{}")
TIME_PER_S = {"s": (1.0, 4), "ms": (1e3, 1), "min": (1 / 60, 7)}
CIRCUMFERENCE_PER_MM = {"mm": (1.0, 4), "cm": (0.1, 5)}
PRESSURE_PER_MMHG = {"mmHg": (1.0, 4), "kPa": (PA_PER_MMHG / PA_PER_KPA, 6)}


@st.composite
def exports(draw):
    """A delimited file of a known trace: its text, the truth and which cells were blanked."""
    sep = draw(st.sampled_from([",", ";", "\t"]))
    decimal = "." if sep == "," else draw(st.sampled_from([".", ","]))
    style = draw(st.sampled_from(UNIT_STYLES))
    trace = chamber_trace(
        duration_s=draw(st.floats(61.0, 200.0)),
        rate_hz=draw(st.sampled_from([5.0, 10.0, 25.0])),
        baseline_mm=draw(st.floats(250.0, 800.0)),
        hold_mmhg=draw(st.floats(20.0, 120.0)),
    )
    change = draw(st.booleans())
    t_unit = draw(st.sampled_from(sorted(TIME_PER_S)))
    c_unit = draw(st.sampled_from(sorted(CIRCUMFERENCE_PER_MM)))
    circumference_mm = trace.circumference_mm - (trace.circumference_mm[0] if change else 0.0)
    columns = {
        "time": (TIME_NAMES, t_unit, trace.t_s, TIME_PER_S[t_unit]),
        "circumference": (
            CHANGE_NAMES if change else ABSOLUTE_NAMES,
            c_unit,
            circumference_mm,
            CIRCUMFERENCE_PER_MM[c_unit],
        ),
    }
    if draw(st.booleans()):
        p_unit = draw(st.sampled_from(sorted(PRESSURE_PER_MMHG)))
        columns["pressure"] = (
            PRESSURE_NAMES,
            p_unit,
            trace.pressure_mmhg,
            PRESSURE_PER_MMHG[p_unit],
        )
    order = draw(st.permutations(sorted(columns)))
    n = trace.t_s.size
    blanks = {
        channel: draw(st.sets(st.integers(5, n - 6).filter(lambda i: i % 3 == 0), max_size=4))
        for channel in order
        if channel != "time"
    }
    names, texts = [], []
    for channel in order:
        spellings, unit, values, (factor, digits) = columns[channel]
        names.append(style.format(draw(st.sampled_from(spellings)), unit))
        text = cells(values * factor, decimal, digits)
        for i in blanks.get(channel, ()):
            text[i] = draw(st.sampled_from(["", "*", "NaN"]))
        texts.append(text)
    lines = [sep.join(names)] + [sep.join(row) for row in zip(*texts, strict=True)]
    truth = {"time": trace.t_s, "circumference": circumference_mm * 1e-3}
    if "pressure" in columns:
        truth["pressure"] = trace.pressure_mmhg * PA_PER_MMHG
    return "\n".join(lines) + "\n", truth, blanks, not change


def _assert_channel(read, truth, blanks, atol):
    """Samples read as written; a blanked one lies between its neighbours (interpolated)."""
    kept = np.setdiff1d(np.arange(truth.size), list(blanks))
    np.testing.assert_allclose(read[kept], truth[kept], atol=atol)
    for i in blanks:
        low, high = sorted((truth[i - 1], truth[i + 1]))
        assert low - atol <= read[i] <= high + atol


@settings(max_examples=60)
@given(exports())
def test_delimited_exports_round_trip_to_si(export):
    text, truth, blanks, absolute = export
    recording = read_recording(text.encode(), filename="export.csv")
    np.testing.assert_allclose(recording.t_s, truth["time"], atol=1e-5)
    _assert_channel(
        recording.circumference_m, truth["circumference"], blanks["circumference"], 2e-5
    )
    assert recording.circumference_is_absolute is absolute
    if "pressure" in truth:
        _assert_channel(recording.pressure_pa, truth["pressure"], blanks["pressure"], 2.0)
    else:
        assert recording.pressure_pa is None
    filled = sum(len(b) for b in blanks.values())
    reported = sum(
        int(w.split(": ")[1].split()[0]) for w in recording.warnings if "interpolated" in w
    )
    assert reported == filled


VALID_CSV = (
    "Time [s],Circumference [mm],Pressure [mmHg]\n"
    + "".join(f"{i / 10:.1f},{400 - (i % 50) / 100:.2f},{(i // 300) * 10}\n" for i in range(700))
).encode()
VALID_LABCHART = (
    "\n".join(
        labchart_block(
            ["Circumference", "Pressure"],
            ["mm", "mmHg"],
            [cells(np.full(700, 400.0)), cells(np.zeros(700))],
            interval_s=0.1,
            excel_day=46000.5,
        )
    )
    + "\n"
).encode()


def _reads_or_refuses(data: bytes, filename: str) -> None:
    try:
        recording = read_recording(data, filename=filename)
    except RecordingError as error:
        assert str(error)
        return
    assert isinstance(recording, Recording)
    assert recording.t_s.size == recording.circumference_m.size >= 2
    assert np.all(np.diff(recording.t_s) > 0)
    assert np.isfinite(recording.circumference_m).all()
    assert recording.duration_s >= 60.0


@settings(max_examples=80)
@given(data=st.binary(max_size=4096), filename=st.sampled_from(["x.csv", "x.txt", "x.xlsx", "x"]))
def test_random_bytes_read_or_are_refused(data, filename):
    _reads_or_refuses(data, filename)


@st.composite
def mutated(draw, original: bytes):
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 6))):
        at = draw(st.integers(0, len(data)))
        action = draw(st.sampled_from(["replace", "delete", "insert"]))
        chunk = draw(
            st.binary(min_size=1, max_size=12)
            | st.sampled_from([b",", b";", b"\t", b"\n", b"*", b"=", b"-", b"1e999"])
        )
        if action == "replace":
            data[at : at + len(chunk)] = chunk
        elif action == "delete":
            del data[at : at + draw(st.integers(1, 400))]
        else:
            data[at:at] = chunk
    return bytes(data)


@settings(max_examples=80)
@given(data=mutated(VALID_CSV))
def test_mutated_csv_reads_or_is_refused(data):
    _reads_or_refuses(data, "r.csv")


@settings(max_examples=60)
@given(data=mutated(VALID_LABCHART))
def test_mutated_labchart_reads_or_is_refused(data):
    _reads_or_refuses(data, "r.txt")


def _valid_xlsx() -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        rows = [("Time [s]", "C [mm]")] + [(i / 10, 400.0) for i in range(700)]
        return write_xlsx(Path(folder) / "r.xlsx", rows).read_bytes()


VALID_XLSX = _valid_xlsx()


@settings(max_examples=30)
@given(data=mutated(VALID_XLSX))
def test_mutated_xlsx_reads_or_is_refused(data):
    _reads_or_refuses(data, "r.xlsx")
