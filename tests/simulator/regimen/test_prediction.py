"""What a regimen is predicted to express: mass balance, the periodic steady state against a
whole session, and more fluid for a longer hold (coarse mesh, short sessions)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.geometry import Geometry
from estimator.units import PA_PER_MMHG
from simulator.prediction import consolidation_degree, predict
from simulator.protocol import TimeSteps
from simulator.regimen import Chamber, Regimen
from simulator.simulation import Scenario

GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)
STEPS = TimeSteps(max_s=8.0)


def regimen(**changes) -> Regimen:
    chambers = tuple(Chamber(0.06, p * PA_PER_MMHG) for p in (60.0, 50.0))
    args = dict(
        chambers=chambers,
        mode="sequential",
        inflation_s=4.0,
        hold_s=10.0,
        deflation_s=4.0,
        pause_s=10.0,
        session_s=600.0,
    )
    args.update(changes)
    return Regimen(**args)


def scenario(model: str = "linear", **changes) -> Scenario:
    return Scenario(
        GEOMETRY, regimen=regimen(**changes), model=model, mesh="coarse", time_steps=STEPS
    )


@pytest.mark.parametrize("model", ["linear", "finite"])
def test_the_tissue_loses_what_flows_out(model):
    prediction = predict(scenario(model, session_s=3 * regimen().cycle_s), steady_tolerance=None)
    result = prediction.result
    expressed = prediction.cycles[0].expressed_m3
    assert expressed > 0
    assert prediction.mass_balance_error < 1e-6
    np.testing.assert_allclose(
        result.tissue_volume_change_m3 + result.outflow_m3, 0.0, atol=1e-6 * expressed
    )
    # every chamber presses its band inward
    assert all(u < 0 for u in prediction.cycles[0].peak_u_r_m)
    assert len(prediction.cycles[0].peak_u_r_m) == 2


def fast_draining(**changes) -> Scenario:
    """Short chambers on a permeable tissue: a drainage time constant below a minute, so
    that the cycles settle within a few minutes."""
    from simulator.materials import Tissue

    chambers = tuple(Chamber(0.03, p * PA_PER_MMHG) for p in (60.0, 50.0))
    return Scenario(
        GEOMETRY,
        tissue=Tissue(permeability_m2=3e-12),
        regimen=regimen(chambers=chambers, **changes),
        mesh="coarse",
        time_steps=STEPS,
    )


def test_a_slowly_draining_tissue_is_simulated_to_the_session_end():
    """A drainage time constant of hours: the tissue keeps compacting from cycle to cycle
    (fluid lost net every cycle), which is no periodic steady state however little the
    expressed volume changes at its turning point."""
    prediction = predict(scenario(session_s=8 * regimen().cycle_s))
    assert prediction.drainage.time_constant_s > 3600
    assert prediction.drainage.sentence().startswith("a 10 s hold lets out ")
    assert not prediction.steady
    assert prediction.cycles_simulated == prediction.cycles_in_session == 8
    assert all(c.net_m3 > 0.1 * c.expressed_m3 for c in prediction.cycles)


def test_the_steady_state_predicts_the_whole_session():
    whole = predict(fast_draining(), steady_tolerance=None)
    steady = predict(fast_draining(), steady_tolerance=0.005)
    assert whole.cycles_simulated == whole.cycles_in_session
    assert steady.steady and steady.cycles_simulated < steady.cycles_in_session
    n = steady.cycles_simulated
    # the simulated cycles are the whole session's first cycles ...
    np.testing.assert_allclose(
        [c.expressed_m3 for c in steady.cycles],
        [c.expressed_m3 for c in whole.cycles[:n]],
        rtol=1e-9,
    )
    # ... and the last of them stands for each of the rest to within the tolerance
    rest = [c.expressed_m3 for c in whole.cycles[n:]]
    last = steady.cycles[-1].expressed_m3
    assert np.max(np.abs(np.array(rest) / last - 1.0)) < 0.005
    assert steady.expressed_per_session_m3 == pytest.approx(
        whole.expressed_per_session_m3, rel=0.01
    )
    t, cumulative = steady.cumulative_expressed()
    assert cumulative[-1] == pytest.approx(steady.expressed_per_session_m3)
    assert np.all(np.diff(cumulative) >= 0) and t[-1] == pytest.approx(
        steady.cycles_in_session * steady.regimen.cycle_s
    )


@settings(max_examples=4, deadline=None)
@given(
    st.floats(4.0, 30.0),
    st.floats(1.0, 30.0),
    st.sampled_from(["sequential", "gradient"]),
)
def test_a_longer_hold_never_expresses_less(hold_s, more_s, mode):
    one_cycle = dict(mode=mode, pause_s=10.0)
    shorter = scenario(
        hold_s=hold_s, session_s=regimen(hold_s=hold_s, **one_cycle).cycle_s, **one_cycle
    )
    longer = scenario(
        hold_s=hold_s + more_s,
        session_s=regimen(hold_s=hold_s + more_s, **one_cycle).cycle_s,
        **one_cycle,
    )
    short_v = predict(shorter, steady_tolerance=None).cycles[0].expressed_m3
    long_v = predict(longer, steady_tolerance=None).cycles[0].expressed_m3
    assert long_v >= short_v * (1.0 - 1e-9)


def test_the_consolidation_degree_rises_from_nothing_to_everything():
    """Terzaghi's U(T): 0 at once, √(4T/π) early, all of it late."""
    assert consolidation_degree(0.0) == pytest.approx(0.0, abs=1e-3)
    assert consolidation_degree(1e-3) == pytest.approx(np.sqrt(4e-3 / np.pi), rel=1e-3)
    assert consolidation_degree(3.0) == pytest.approx(1.0, abs=1e-3)
    degrees = [consolidation_degree(t) for t in np.geomspace(1e-4, 3.0, 20)]
    assert np.all(np.diff(degrees) > 0)
