"""The periodic Newton predictor: it looks a whole period back only, and the solution it
leads to is the one the plain predictor gives, in fewer iterations (coarse mesh)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.geometry import Geometry
from estimator.units import PA_PER_MMHG
from simulator.constitutive import FORMULATIONS
from simulator.materials import Skin, Tissue
from simulator.protocol import TimeSteps
from simulator.regimen import Chamber, Regimen
from simulator.section import limb_section
from simulator.spaces import build_spaces
from simulator.stepping import LastPeriod, TimeStepper

GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)


def square_wave(t: float) -> float:
    return 1.0 if t % 10.0 < 5.0 else 0.0


@settings(max_examples=50, deadline=None)
@given(
    steps=st.lists(st.sampled_from([0.5, 1.0, 2.5]), min_size=1, max_size=40),
    dt=st.sampled_from([0.5, 1.0, 2.5, 3.0]),
)
def test_the_increment_is_the_one_a_period_back_or_none(steps, dt):
    """As a run uses it: after each accepted step, the next step from the latest time."""
    last = LastPeriod(10.0, square_wave)
    kept = list(np.cumsum([0.0, *steps]))
    for t in kept:
        last.add(float(t), np.array([t**2]))
    t0, t1 = kept[-1], kept[-1] + dt
    increment = last.increment(t0, t1)
    stored = all(any(abs(t - 10.0 - s) < 1e-9 for s in kept) for t in (t0, t1))
    same_phase = all(square_wave(t - 10.0) == square_wave(t) for t in (t0, t1))
    if stored and same_phase:
        assert increment is not None
        np.testing.assert_allclose(increment, [(t1 - 10.0) ** 2 - (t0 - 10.0) ** 2])
    else:
        assert increment is None


def test_a_pressure_that_does_not_repeat_gets_no_periodic_increment():
    last = LastPeriod(10.0, lambda t: t)  # a ramp: no two times a period apart match
    for t in (0.0, 1.0, 2.0, 10.0, 11.0):
        last.add(t, np.array([t]))
    assert last.increment(11.0, 12.0) is None


def test_the_periodic_predictor_reaches_the_same_solution_in_fewer_iterations():
    regimen = Regimen(
        tuple(Chamber(0.06, p * PA_PER_MMHG) for p in (60.0, 50.0)),
        mode="sequential",
        inflation_s=4.0,
        hold_s=10.0,
        deflation_s=4.0,
        pause_s=10.0,
        session_s=3 * 42.0,
    )
    loading = regimen.loading()
    section = limb_section(
        outer_radius_m=GEOMETRY.outer_radius_m,
        core_radius_m=GEOMETRY.core_radius_m,
        chambers_m=loading.chambers_m,
        drainage_length_m=GEOMETRY.drainage_length_m,
        tissue=Tissue(),
        skin=Skin(),
        mesh="coarse",
    )
    spaces = build_spaces(section)
    times = loading.step_times(TimeSteps(max_s=8.0))
    runs = {}
    for period in (None, loading.period_s):
        stepper = TimeStepper(spaces, FORMULATIONS["finite"])
        runs[period] = (stepper.run(times, loading.pressure_pa, period_s=period), stepper.stats)
    (plain, plain_stats), (periodic, periodic_stats) = runs.values()
    u = np.array(plain.control_u_r_m)
    np.testing.assert_allclose(periodic.control_u_r_m, u, rtol=0, atol=1e-6 * np.abs(u).max())
    out = np.array(plain.outflow_m3)
    np.testing.assert_allclose(periodic.outflow_m3, out, rtol=0, atol=1e-6 * np.abs(out).max())
    assert periodic_stats.newton_iterations < 0.9 * plain_stats.newton_iterations
