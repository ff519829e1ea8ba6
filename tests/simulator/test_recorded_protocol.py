"""The protocol of a measured recording: the detected holds, on the simulation's clock."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.cycles import Hold, detect_holds
from estimator.synthetic import DemoParameters, synthesize
from estimator.units import PA_PER_MMHG
from simulator.errors import SimulatorError
from simulator.protocol import LEAD_S, Cycle, Protocol, recorded_protocol


@st.composite
def cycle(draw) -> Cycle:
    """A cycle as a recording can show it: deflation as long as the inflation, or cut short
    by the next inflation (no pause)."""
    pressure = draw(st.floats(20.0, 150.0)) * PA_PER_MMHG
    ramp, hold = draw(st.floats(0.5, 10.0)), draw(st.floats(60.0, 300.0))
    if draw(st.booleans()):
        return Cycle(pressure, ramp, hold, draw(st.floats(0.0, 120.0)))
    return Cycle(pressure, ramp, hold, 0.0, draw(st.floats(0.1, ramp)))


def _shifted(holds: list[Hold], by: float) -> list[Hold]:
    return [
        dataclasses.replace(
            h,
            t_inflate_s=h.t_inflate_s + by,
            t_plateau_s=h.t_plateau_s + by,
            t_release_s=h.t_release_s + by,
            t_end_s=h.t_end_s + by,
        )
        for h in holds
    ]


@settings(max_examples=40)
@given(
    st.lists(cycle(), min_size=1, max_size=4),
    st.floats(0.0, 200.0),
    st.floats(-50.0, 5000.0),
)
def test_holds_on_any_clock_come_back_exactly(cycles, lead, start):
    """Holds of any timing, detected on a recording whose clock starts anywhere, are the
    recorded protocol's holds again, and its pressure follows them."""
    truth = Protocol(tuple(cycles), lead_s=lead)
    detected = _shifted(truth.holds(), start)
    recorded = recorded_protocol(detected, recording_start_s=start)
    again = recorded.holds()
    for a, b in zip(again, detected, strict=True):
        for name in ("pressure_pa", "t_inflate_s", "t_plateau_s", "t_release_s", "t_end_s"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-6)
    assert recorded.protocol.lead_s >= LEAD_S
    assert recorded.protocol.lead_s >= lead - 1e-9
    t = np.linspace(start, detected[-1].t_end_s, 2001)
    np.testing.assert_allclose(
        recorded.protocol.pressure_pa(recorded.simulation_time_s(t)),
        truth.pressure_pa(t - start),
        atol=1e-6 * max(c.pressure_pa for c in cycles),
    )


def test_protocol_of_a_detected_recording_reproduces_its_holds_and_pressure():
    params = DemoParameters(
        pressures_mmhg=(50.0, 80.0, 100.0),
        hold_s=150.0,
        pause_s=40.0,
        lead_s=8.0,  # shorter than the simulation's lead-in: the clocks must be shifted
        sampling_hz=20.0,
        spikes=0,
    )
    recording = synthesize(params)
    holds = detect_holds(recording)
    recorded = recorded_protocol(holds, float(recording.t_s[0]))
    assert recorded.offset_s == pytest.approx(LEAD_S - holds[0].t_inflate_s)
    for a, b in zip(recorded.holds(), holds, strict=True):
        assert a.pressure_pa == pytest.approx(b.pressure_pa)
        assert a.t_inflate_s == pytest.approx(b.t_inflate_s, abs=1e-9)
        assert a.t_plateau_s == pytest.approx(b.t_plateau_s, abs=1e-9)
        assert a.t_release_s == pytest.approx(b.t_release_s, abs=1e-9)
        assert a.t_end_s == pytest.approx(b.t_end_s, abs=1e-9)
    simulated = recorded.protocol.pressure_pa(recorded.simulation_time_s(recording.t_s))
    on_plateaus = np.zeros(recording.samples, dtype=bool)
    for h in holds:  # the detector calls the plateau reached at 95 % of its level: skip 1 s
        on_plateaus |= (recording.t_s > h.t_plateau_s + 1) & (recording.t_s < h.t_release_s - 1)
    # the detected pressure is the median of the noisy channel: within its noise
    error = simulated - recording.pressure_pa
    assert np.max(np.abs(error[on_plateaus])) < 4 * params.pressure_noise_mmhg * PA_PER_MMHG
    assert np.sqrt(np.mean(error**2)) < 0.02 * max(params.pressures_mmhg) * PA_PER_MMHG


def test_holds_out_of_order_are_rejected_with_the_hold_named():
    good = Protocol.standard((50.0, 80.0)).holds()
    overlapping = [good[0], dataclasses.replace(good[1], t_inflate_s=good[0].t_release_s)]
    with pytest.raises(SimulatorError, match="hold 2 starts"):
        recorded_protocol(overlapping, 0.0)
    backwards = [dataclasses.replace(good[0], t_plateau_s=good[0].t_inflate_s - 1.0)]
    with pytest.raises(SimulatorError, match="hold 1"):
        recorded_protocol(backwards, 0.0)
    with pytest.raises(SimulatorError, match="no hold"):
        recorded_protocol([], 0.0)
