"""The simulation entry point: its outputs and its checks on the input."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.geometry import Geometry
from simulator import Cycle, Protocol, Scenario, SimulatorError, Skin, simulate
from simulator.spaces import build_spaces
from tests.simulator.sections import paper_section

GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0)


def test_fields_honour_the_boundary_conditions_at_the_requested_time():
    t_field = 60.0  # mid-hold
    scenario = Scenario(
        GEOMETRY,
        protocol=Protocol.standard((50.0,), hold_s=60.0, pause_s=20.0),
        model="linear",
        mesh="coarse",
        field_times_s=(t_field,),
    )
    progress: list[float] = []
    result = simulate(scenario, progress=progress.append)
    assert progress[-1] == pytest.approx(1.0) and progress == sorted(progress)
    (snapshot,) = result.fields
    assert snapshot.t_s == pytest.approx(t_field)
    assert t_field in result.t_s
    core = np.isclose(snapshot.r_m, GEOMETRY.core_radius_m)
    drained = np.isclose(snapshot.z_m, snapshot.z_m.max())
    assert np.all(snapshot.u_r_m[core] == 0.0)
    assert np.all(snapshot.pore_pressure_pa[drained] == 0.0)
    assert snapshot.pore_pressure_pa.max() > 0.1 * 50 * 133.322  # loaded tissue is pressurised
    control = np.argmin(np.hypot(snapshot.r_m - 0.09, snapshot.z_m - 0.045))
    assert snapshot.u_r_m[control] == pytest.approx(np.interp(t_field, result.t_s, result.u_r_m))


def test_pressure_unknowns_touching_only_skin_are_removed():
    spaces = build_spaces(paper_section("coarse"))
    n_u = spaces.u_basis.N
    skin_elements = ~spaces.section.is_tissue
    skin_only = np.setdiff1d(
        spaces.p_basis.element_dofs[:, skin_elements],
        spaces.p_basis.element_dofs[:, ~skin_elements],
    )
    assert skin_only.size > 0
    assert np.all(spaces.reduced[n_u + skin_only] < 0)


def test_unknown_model_and_mesh_are_rejected():
    with pytest.raises(SimulatorError, match="model"):
        Scenario(GEOMETRY, model="nonlinear")
    with pytest.raises(SimulatorError, match="mesh"):
        simulate(Scenario(GEOMETRY, mesh="ultra"))


def test_skin_as_thick_as_the_layer_is_rejected():
    with pytest.raises(SimulatorError, match="skin"):
        simulate(Scenario(GEOMETRY, skin=Skin(thickness_m=0.03)))


def test_a_hold_too_short_to_split_is_left_out_with_the_reason():
    long, short = Cycle(6666.0, 5.0, 90.0, 20.0), Cycle(10666.0, 5.0, 30.0, 10.0)
    protocol = Protocol((long, short))
    result = simulate(Scenario(GEOMETRY, protocol=protocol, model="linear", mesh="coarse"))
    assert [c.hold.index for c in result.cycles] == [0]
    assert any("cycle 2" in w and "not split" in w for w in result.warnings)
