"""Splitting one hold into undrained drop and drained creep (METHOD.md section 5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.cycles import Hold
from estimator.errors import AnalysisError
from estimator.split import split_hold


def _curve(t, *, drop_m, slope_m_per_s, t_inflate, ramp_s, hold_s, tau_s=1.5):
    """A noise-free simulated-style curve: ramped drop with a fast transient, linear creep
    from the plateau on, release at the end of the hold."""
    t_plateau = t_inflate + ramp_s
    loading = np.clip((t - t_inflate) / ramp_s, 0, 1)
    transient = np.where(t > t_plateau, 1 - np.exp(-(t - t_plateau) / tau_s), 0.0)
    undrained = drop_m * (0.7 * loading + 0.3 * transient)
    creep = slope_m_per_s * np.clip(t - t_plateau, 0, hold_s)
    return 0.55 - undrained + creep


@settings(max_examples=30)
@given(
    drop_mm=st.floats(0.5, 60.0),
    creep_mm_per_min=st.one_of(st.just(0.0), st.floats(0.01, 3.0)),
    hold_s=st.floats(60.0, 300.0),
    t_inflate=st.sampled_from([0.0, 30.0]),
    step_s=st.sampled_from([0.2, 1.0, 2.0]),
)
def test_noise_free_curves_split_exactly(drop_mm, creep_mm_per_min, hold_s, t_inflate, step_s):
    t = np.arange(0.0, t_inflate + 5 + hold_s + 30, step_s)
    slope = -creep_mm_per_min * 1e-3 / 60
    c = _curve(
        t,
        drop_m=drop_mm * 1e-3,
        slope_m_per_s=slope,
        t_inflate=t_inflate,
        ramp_s=5.0,
        hold_s=hold_s,
    )
    hold = Hold(0, 6666.1, t_inflate, t_inflate + 5, t_inflate + 5 + hold_s, t[-1])
    split = split_hold(t, c, hold)
    assert split.baseline_m == pytest.approx(0.55)
    assert split.delta_c_undrained_m == pytest.approx(drop_mm * 1e-3, rel=1e-6, abs=1e-9)
    # What is left of the transient 20 s on (e^-13 of it) tilts the line a little.
    assert split.slope_m_per_s == pytest.approx(slope, rel=1e-6, abs=1e-7 * drop_mm * 1e-3)
    # ΔC_d accumulates from the plateau to the end-of-hold level (the paper's u_ed): for a
    # linear creep its rate is the slope.
    assert split.drained_s == pytest.approx(hold_s - 1.0 - 5.0, abs=step_s + 0.5)
    assert split.delta_c_drained_m == pytest.approx(
        -slope * split.drained_s, rel=1e-6, abs=1e-7 * drop_mm * 1e-3 * hold_s
    )
    assert split.drained_slope_m_per_s == pytest.approx(slope, rel=1e-6, abs=1e-7 * drop_mm * 1e-3)
    assert split.creep_detected == (creep_mm_per_min > 0)
    assert split.fit_start_s >= hold.t_plateau_s + 20
    assert split.fit_end_s <= hold.t_release_s
    assert split.flags == ()


def test_a_hold_too_short_for_the_creep_fit_is_an_error_naming_the_cycle():
    t = np.arange(0.0, 100.0, 0.1)
    c = _curve(t, drop_m=0.02, slope_m_per_s=0.0, t_inflate=10.0, ramp_s=5.0, hold_s=30.0)
    hold = Hold(1, 10665.8, 10.0, 15.0, 45.0, 100.0)
    with pytest.raises(AnalysisError, match=r"cycle 2 \(80 mmHg\): the hold lasts 30 s"):
        split_hold(t, c, hold)


def test_a_hold_that_starts_before_the_recording_is_an_error():
    t = np.arange(10.0, 300.0, 0.5)
    c = np.full(t.size, 0.5)
    hold = Hold(0, 6666.1, 5.0, 10.0, 200.0, 300.0)
    with pytest.raises(AnalysisError, match="no samples before the inflation"):
        split_hold(t, c, hold)


def test_gaps_in_the_recording_do_not_disturb_the_split():
    t = np.arange(0.0, 260.0, 0.05)
    c = _curve(t, drop_m=0.02, slope_m_per_s=-1e-5, t_inflate=30.0, ramp_s=5.0, hold_s=180.0)
    keep = (t < 100) | (t > 130)  # a 30-s hole in the middle of the fit window
    hold = Hold(0, 6666.1, 30.0, 35.0, 215.0, t[-1])
    split = split_hold(t[keep], c[keep], hold)
    assert split.delta_c_undrained_m == pytest.approx(0.02, rel=1e-6)
    assert split.slope_m_per_s == pytest.approx(-1e-5, rel=1e-6)


def _curved_creep(t, *, t_inflate=30.0, ramp_s=5.0, hold_s=180.0, tau_s=30.0):
    """A noise-free curve whose creep slows down (as the poroelastic creep does): the
    straight creep line leaves its early, steep part far from the line."""
    t_plateau = t_inflate + ramp_s
    loading = np.clip((t - t_inflate) / ramp_s, 0, 1)
    creep = 3e-3 * (1 - np.exp(-np.clip(t - t_plateau, 0, hold_s) / tau_s))
    return 0.55 - 0.02 * loading - creep


CURVED_HOLD = Hold(0, 6666.1, 30.0, 35.0, 215.0, 259.9)


@pytest.mark.parametrize("tau_s", [30.0, 80.0, 300.0])
def test_a_smoothly_curved_creep_is_not_taken_for_motion_artefacts(tau_s):
    # At τ = 30 s the biweight leaves the steep start of the creep out of the line; those
    # points follow their neighbours, so they are no artefact.
    t = np.arange(0.0, 260.0, 0.1)
    split = split_hold(t, _curved_creep(t, tau_s=tau_s), CURVED_HOLD)
    assert "artefacts" not in [f.code for f in split.findings]
    # Whether the curvature is flagged is not asserted here: on a noise-free curve the
    # noise model rests on 2 degrees of freedom, the flag's bar is then 8.8 standard errors,
    # and the curvature's statistic sits at 6-10 for every τ from 50 to 150 s, so the
    # answer turns on rounding. Where it is flagged, the creep slows down.
    curved = [f for f in split.findings if f.code == "creep_not_linear"]
    assert all(f.value < 0 for f in curved)


def test_spikes_on_a_smoothly_curved_creep_are_flagged_as_motion_artefacts():
    t = np.arange(0.0, 260.0, 0.1)
    clean = _curved_creep(t)
    spiky = clean.copy()
    for start in (100.0, 150.0):  # two 0.3-s, 5-mm motion spikes in the fit window
        spiky[(t >= start) & (t < start + 0.3)] += 5e-3
    split = split_hold(t, spiky, CURVED_HOLD)
    reference = split_hold(t, clean, CURVED_HOLD)
    flagged = [f for f in split.flags if "motion artefacts" in f]
    assert len(flagged) == 1
    (artefacts,) = [f for f in split.findings if f.code == "artefacts"]
    assert 2 <= artefacts.value <= 4  # each spike touches one or two 0.5-s bins
    assert split.slope_m_per_s == pytest.approx(reference.slope_m_per_s, rel=0.02)
