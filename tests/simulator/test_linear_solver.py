"""Both LU back ends solve the tangent, and PARDISO's reused analysis survives new values."""

from __future__ import annotations

import numpy as np
import pytest

from simulator.constitutive import FiniteStrain
from simulator.kernel import PoroelasticKernel
from simulator.linear_solver import PardisoLU, SuperLU
from simulator.spaces import build_spaces
from tests.simulator.sections import paper_section


@pytest.fixture(scope="module")
def tangents():
    """Two tangents of one pattern: at rest, and loaded at another state and step."""
    spaces = build_spaces(paper_section("coarse"))
    kernel = PoroelasticKernel(spaces, FiniteStrain)
    rest = np.zeros(spaces.n_full)
    state = spaces.expand(np.random.default_rng(0).normal(size=spaces.n_free)) * 1e-5
    state[spaces.u_basis.N :] *= 1e8  # pressures of ~1 kPa
    first = kernel.evaluate(rest, kernel.volume(rest), 0.0, 1.0, tangent=True).tangent
    second = kernel.evaluate(state, kernel.volume(rest), 1e4, 8.0, tangent=True).tangent
    assert np.array_equal(first.indices, second.indices)
    n_force = int(np.count_nonzero(spaces.reduced[: spaces.u_basis.N] >= 0))
    return first, second, spaces.restrict(state), n_force


@pytest.mark.parametrize("backend", [SuperLU, PardisoLU])
def test_refactorised_solution_solves_the_new_matrix(tangents, backend):
    if backend is PardisoLU:
        pytest.importorskip("pypardiso")
    *matrices, exact, n_u = tangents
    lu = backend()
    try:
        for matrix in matrices:
            lu.factorise(matrix)
            x = lu.solve(matrix @ exact)
            # The blocks mix units (N and m³ per radian), so the pivoting loses digits; a
            # wrongly reused analysis would give errors of order one.
            for block in (slice(0, n_u), slice(n_u, None)):
                error = np.abs(x[block] - exact[block]).max()
                assert error < 1e-5 * np.abs(exact[block]).max()
    finally:
        lu.release()
