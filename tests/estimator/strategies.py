"""Hypothesis strategies for synthetic chamber tests over the clinical parameter ranges."""

from __future__ import annotations

import math

from hypothesis import assume
from hypothesis import strategies as st

from estimator.synthetic import DemoParameters, squeeze_at_release_m

PROTOCOL_MMHG = (50.0, 80.0, 100.0, 120.0, 140.0)
MAX_SAMPLES = 120_000  # keeps one example well under a second
MAX_SQUEEZE = 0.8  # share of the layer the limb may lose by the end of a hold


@st.composite
def demo_parameters(draw, *, permeability=None, with_pressure=None, **fixed) -> DemoParameters:
    """Physically possible demo parameters: the drop and creep stay inside the layer."""
    outer = draw(st.floats(50.0, 110.0))
    layer = draw(st.floats(8.0, 40.0))
    cycles = draw(st.integers(2, 5))
    hold = draw(st.floats(60.0, 300.0))
    pause = draw(st.floats(30.0, 120.0))
    lead = 40.0
    total = lead + cycles * (hold + pause + 10.0)
    sampling = min(draw(st.floats(5.0, 1000.0)), MAX_SAMPLES / total)
    if permeability is None:
        permeability = 10 ** draw(st.floats(-15.0, -12.0))
    values = {
        "outer_radius_mm": outer,
        "core_radius_mm": outer - layer,
        "shear_modulus_kpa": draw(st.floats(2.0, 60.0)),
        "permeability_m2": permeability,
        "pressures_mmhg": PROTOCOL_MMHG[:cycles],
        "hold_s": hold,
        "pause_s": pause,
        "lead_s": lead,
        "sampling_hz": sampling,
        "noise_mm": draw(st.floats(0.005, 0.05)),
        "pulse_mm": draw(st.floats(0.0, 0.15)),
        "wander_mm": draw(st.floats(0.0, 0.03)),
        "drift_mm_per_min": 0.0,
        "spikes": draw(st.integers(0, 2)),
        "with_pressure": draw(st.booleans()) if with_pressure is None else with_pressure,
        "seed": draw(st.integers(0, 2**16)),
    }
    values.update(fixed)
    params = DemoParameters(**values)
    assume(squeeze_share(params) < MAX_SQUEEZE)
    return params


def squeeze_share(params: DemoParameters) -> float:
    """The largest share of the layer lost by the end of a hold."""
    layer = 2 * math.pi * (params.outer_radius_mm - params.core_radius_mm) * 1e-3
    return max(squeeze_at_release_m(params)) / layer
