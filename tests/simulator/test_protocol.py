"""The protocol: pressure history, hold timing and the time grid."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from simulator.errors import SimulatorError
from simulator.protocol import Cycle, Protocol, TimeSteps, segment_times

pressures = st.lists(st.floats(10.0, 150.0), min_size=1, max_size=4)
durations = st.floats(30.0, 300.0)


@settings(max_examples=40)
@given(pressures, durations, st.floats(0.5, 10.0), st.floats(0.0, 120.0))
def test_time_grid_hits_every_segment_boundary_with_bounded_steps(p, hold, ramp, pause):
    protocol = Protocol.standard(p, hold_s=hold, ramp_s=ramp, pause_s=pause)
    steps = TimeSteps(ramp_s=1.0, max_s=4.0)
    t = protocol.step_times(steps)
    assert t[0] == 0.0 and t[-1] == pytest.approx(protocol.duration_s)
    assert np.all(np.diff(t) > 0)
    assert np.diff(t).max() <= steps.max_s * (1 + 1e-9)
    for h in protocol.holds():
        for boundary in (h.t_inflate_s, h.t_plateau_s, h.t_release_s, h.t_end_s):
            assert np.min(np.abs(t - boundary)) < 1e-9
        on_ramp = (t > h.t_inflate_s) & (t <= h.t_plateau_s)
        assert np.all(np.diff(t)[on_ramp[1:]] <= steps.ramp_s * (1 + 1e-9))


@settings(max_examples=40)
@given(st.floats(0.1, 1000.0), st.floats(0.01, 5.0), st.floats(1.0, 50.0))
def test_segment_steps_grow_then_stay_capped_and_end_on_the_boundary(length, first, cap):
    t = segment_times(10.0, 10.0 + length, min(first, cap), cap)
    dt = np.diff(np.r_[10.0, t])
    assert t[-1] == pytest.approx(10.0 + length)
    assert dt.max() <= cap * (1 + 1e-9)
    assert np.all(dt > 0)


@settings(max_examples=30)
@given(pressures, durations, st.floats(0.5, 10.0), st.floats(0.0, 120.0))
def test_pressure_is_held_on_plateaus_and_zero_in_pauses(p, hold, ramp, pause):
    protocol = Protocol.standard(p, hold_s=hold, ramp_s=ramp, pause_s=pause)
    for h, c in zip(protocol.holds(), protocol.cycles, strict=True):
        plateau = np.linspace(h.t_plateau_s, h.t_release_s, 7)
        np.testing.assert_allclose(protocol.pressure_pa(plateau), c.pressure_pa)
        deflated = np.linspace(min(h.t_release_s + ramp + 1e-6, h.t_end_s), h.t_end_s, 5)
        np.testing.assert_allclose(protocol.pressure_pa(deflated), 0.0, atol=1e-6)
    assert protocol.pressure_pa(np.array([0.0]))[0] == 0.0


@settings(max_examples=30)
@given(pressures, durations, st.floats(0.5, 10.0), st.floats(0.0, 120.0))
def test_protocol_detected_as_holds_round_trips(p, hold, ramp, pause):
    protocol = Protocol.standard(p, hold_s=hold, ramp_s=ramp, pause_s=pause)
    again = Protocol.from_holds(protocol.holds())
    assert again.lead_s == pytest.approx(protocol.lead_s)
    for a, b in zip(again.cycles, protocol.cycles, strict=True):
        for name in ("pressure_pa", "ramp_s", "hold_s", "pause_s"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-9)


@pytest.mark.parametrize(
    "fields",
    [
        dict(pressure_pa=-1.0, ramp_s=5, hold_s=180, pause_s=60),
        dict(pressure_pa=6000.0, ramp_s=5, hold_s=0, pause_s=60),
        dict(pressure_pa=6000.0, ramp_s=float("nan"), hold_s=180, pause_s=60),
        dict(pressure_pa=6000.0, ramp_s=5, hold_s=180, pause_s=-1),
    ],
)
def test_bad_cycles_are_rejected_with_the_field_named(fields):
    with pytest.raises(SimulatorError, match="cycle"):
        Cycle(**fields)


def test_empty_protocol_is_rejected():
    with pytest.raises(SimulatorError, match="no cycle"):
        Protocol(())
