"""Safe repairs only: short gaps interpolated, long gaps cut, motion spikes bridged."""

from __future__ import annotations

import re

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from estimator.io import read_recording
from estimator.io.spikes import repair_spikes
from tests.estimator.io.signals import cells, chamber_trace, write_delimited

HEADER = ["Time [s]", "Circumference [mm]", "Pressure [mmHg]"]


def _write(tmp_path, trace, circumference_cells=None):
    columns = [
        cells(trace.t_s),
        circumference_cells or cells(trace.circumference_mm),
        cells(trace.pressure_mmhg),
    ]
    return write_delimited(tmp_path / "r.csv", HEADER, columns)


def test_isolated_missing_samples_are_interpolated(tmp_path):
    trace = chamber_trace(rate_hz=20)
    column = cells(trace.circumference_mm)
    holes = [100, 101, 102, 900, 2500]
    for i in holes:
        column[i] = ""
    recording = read_recording(_write(tmp_path, trace, column))
    assert recording.samples == trace.t_s.size
    np.testing.assert_allclose(
        recording.circumference_m[holes], trace.circumference_mm[holes] * 1e-3, atol=2e-6
    )
    assert recording.warnings == (
        "circumference (column 'Circumference [mm]'): 5 missing samples in 3 short gaps "
        "(at most 0.5 s) were interpolated",
    )


def test_long_gaps_and_gaps_at_the_ends_are_cut_from_the_time_axis(tmp_path):
    trace = chamber_trace(rate_hz=10)
    column = cells(trace.circumference_mm)
    cut = [0, 1, *range(600, 620)]  # the first two samples, and 2 s from 60 s
    for i in cut:
        column[i] = "*"
    recording = read_recording(_write(tmp_path, trace, column))
    kept = np.setdiff1d(np.arange(trace.t_s.size), cut)
    np.testing.assert_allclose(recording.t_s, trace.t_s[kept])
    np.testing.assert_allclose(recording.circumference_m, trace.circumference_mm[kept] * 1e-3)
    np.testing.assert_allclose(recording.pressure_pa.size, kept.size)
    (warning,) = recording.warnings
    assert warning.startswith("circumference (column 'Circumference [mm]'): 2 longer stretches")
    assert "(22 samples)" in warning and "0.00-0.10 s, 60.00-61.90 s" in warning


def test_rows_without_time_are_left_out_and_reported(tmp_path):
    trace = chamber_trace(rate_hz=10)
    times = cells(trace.t_s)
    times[50] = ""
    recording = read_recording(
        write_delimited(tmp_path / "r.csv", HEADER[:2], [times, cells(trace.circumference_mm)])
    )
    assert recording.samples == trace.t_s.size - 1
    assert recording.warnings == (
        "1 rows without a time value were left out (the first at line 52)",
    )


def _with_spike(trace, at_s, height_mm, width_s):
    """A trapezoid excursion: 30 ms up, flat, 30 ms down, back to the same level."""
    rise = np.clip((trace.t_s - at_s) / 0.03, 0, 1) - np.clip(
        (trace.t_s - at_s - width_s) / 0.03, 0, 1
    )
    return trace.circumference_mm + height_mm * rise


def test_motion_spikes_are_replaced_and_reported(tmp_path):
    trace = chamber_trace(rate_hz=100, pulse_mm=0.1)
    spiky = _with_spike(trace, 80.0, 3.0, 0.2)
    spiky = spiky - _with_spike(trace, 170.0, 5.0, 0.3) + trace.circumference_mm
    recording = read_recording(_write(tmp_path, trace, cells(spiky)))
    error_mm = np.abs(recording.circumference_m * 1e3 - trace.circumference_mm)
    assert error_mm.max() < 0.25  # the pulse under the spike is lost, nothing more
    untouched = (np.abs(trace.t_s - 80.1) > 0.5) & (np.abs(trace.t_s - 170.15) > 0.5)
    np.testing.assert_allclose(
        recording.circumference_m[untouched] * 1e3, np.round(spiky[untouched], 4), rtol=1e-12
    )
    (warning,) = recording.warnings
    assert warning.startswith("2 motion spikes in the circumference (at 79.9")
    assert re.search(r"up to 4\.\d mm\) were replaced by interpolation$", warning)


def test_fast_inflation_drops_and_the_pulse_are_not_spikes(tmp_path):
    trace = chamber_trace(rate_hz=100, pulse_mm=0.15, hold_mmhg=120, ramp_s=1.0)
    recording = read_recording(_write(tmp_path, trace))
    np.testing.assert_allclose(
        recording.circumference_m * 1e3, np.round(trace.circumference_mm, 4), rtol=1e-12
    )
    assert recording.warnings == ()


@settings(max_examples=40)
@given(
    height_mm=st.floats(1.0, 10.0) | st.floats(-10.0, -1.0),
    width_s=st.floats(0.05, 0.4),
    at_s=st.floats(5.0, 25.0) | st.floats(40.0, 145.0) | st.floats(160.0, 195.0),
    rate_hz=st.sampled_from([20.0, 50.0, 100.0, 200.0]),
)
def test_spikes_of_any_size_away_from_the_ramps_are_bridged(height_mm, width_s, at_s, rate_hz):
    # On an inflation or deflation ramp the levels around a spike differ, so a
    # spike there is left alone rather than risk flattening the ramp.
    assume(width_s >= 2 / rate_hz)
    trace = chamber_trace(rate_hz=rate_hz, pulse_mm=0.1)
    spiky_m = _with_spike(trace, at_s, height_mm, width_s) * 1e-3
    repaired, warnings = repair_spikes(trace.t_s, spiky_m)
    assert np.abs(repaired * 1e3 - trace.circumference_mm).max() < 0.3 + abs(height_mm) * 0.05
    assert len(warnings) == 1 and warnings[0].startswith("1 motion spikes")


@settings(max_examples=40)
@given(
    hold_mmhg=st.floats(20.0, 150.0),
    ramp_s=st.floats(0.5, 10.0),
    pulse_mm=st.floats(0.0, 0.3),
    rate_hz=st.sampled_from([5.0, 10.0, 100.0, 500.0]),
)
def test_drops_and_pulses_are_never_touched(hold_mmhg, ramp_s, pulse_mm, rate_hz):
    trace = chamber_trace(rate_hz=rate_hz, hold_mmhg=hold_mmhg, ramp_s=ramp_s, pulse_mm=pulse_mm)
    circumference_m = trace.circumference_mm * 1e-3
    repaired, warnings = repair_spikes(trace.t_s, circumference_m)
    assert repaired is circumference_m
    assert warnings == []
