"""Both LU back ends solve the tangent, PARDISO's reused analysis survives new values, and
SuperLU's diagonal pivots are backward stable or replaced by threshold pivots."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from simulator.constitutive import FiniteStrain
from simulator.kernel import PoroelasticKernel
from simulator.linear_solver import BACKWARD_ERROR, PardisoLU, SuperLU, backward_error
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


def test_diagonal_pivots_solve_the_mass_rows_of_the_tangent_to_round_off(tangents):
    *matrices, exact, _ = tangents
    for matrix in matrices:
        lu = SuperLU()
        lu.factorise(matrix)
        rhs = matrix @ exact
        # threshold pivoting leaves ~1e-6 in the mass rows (their scale is ~1e-12 of the
        # force rows')
        assert backward_error(matrix.tocsc(), lu.solve(rhs), rhs) < 1e-13


@pytest.mark.parametrize(
    "rows",
    [
        [[0.0, 1.0], [1.0, 0.0]],  # a zero diagonal pivot
        [[1e-17, 1.0], [1.0, 1.0]],  # a diagonal pivot that loses every digit
    ],
)
def test_where_diagonal_pivots_fail_threshold_pivoting_solves(rows):
    matrix = sp.csr_matrix(np.array(rows))
    lu = SuperLU()
    lu.factorise(matrix)
    rhs = np.array([1.0, 2.0])
    x = lu.solve(rhs)
    np.testing.assert_allclose(x, np.linalg.solve(matrix.toarray(), rhs), rtol=1e-12)
    assert backward_error(matrix.tocsc(), x, rhs) < 1e-15


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 12),
    seed=st.integers(0, 2**32 - 1),
    diagonal=st.floats(0.0, 10.0),
)
def test_every_solve_is_backward_stable(n, seed, diagonal):
    """Whatever the diagonal (zero, tiny or dominant), the solution is backward stable: the
    diagonal pivots where they are, threshold pivots where they are not."""
    rng = np.random.default_rng(seed)
    dense = rng.normal(size=(n, n)) + diagonal * np.eye(n)
    dense[np.abs(dense) < 0.3] = 0.0
    dense += np.diag(rng.choice([0.0, 1e-16, 1.0], size=n))
    if abs(np.linalg.det(dense)) < 1e-6 or np.linalg.cond(dense) > 1e8:
        return  # singular or nearly so: no solution to check
    matrix = sp.csr_matrix(dense)
    rhs = rng.normal(size=n)
    lu = SuperLU()
    lu.factorise(matrix)
    x = lu.solve(rhs)
    assert backward_error(matrix.tocsc(), x, rhs) <= BACKWARD_ERROR
    np.testing.assert_allclose(dense @ x, rhs, atol=1e-8 * (np.abs(dense) @ np.abs(x)).max())
