"""The vectorised kernel: exact derivative of its residual, and equal to scikit-fem's forms."""

from __future__ import annotations

import numpy as np
import pytest

from simulator.constitutive import FiniteStrain, SmallStrain
from simulator.kernel import PoroelasticKernel
from simulator.spaces import build_spaces
from tests.simulator.sections import paper_section
from tests.simulator.skfem_forms import reduction, reference_system

PRESSURE_PA, DT_S = 80 * 133.322, 2.0


@pytest.fixture(scope="module")
def spaces():
    return build_spaces(paper_section("coarse"))


def _state(spaces, seed: int) -> np.ndarray:
    """A random admissible state: displacements of ~10 µm (strains of a few %), pressures of
    a few kPa, constrained unknowns zero."""
    rng = np.random.default_rng(seed)
    x = spaces.expand(rng.normal(size=spaces.n_free))
    x[: spaces.u_basis.N] *= 1e-5
    x[spaces.u_basis.N :] *= 3e3
    return x


@pytest.mark.parametrize("formulation", [FiniteStrain, SmallStrain])
def test_tangent_matches_central_differences_of_the_residual(spaces, formulation):
    kernel = PoroelasticKernel(spaces, formulation)
    x, x_prev, direction = (_state(spaces, seed) for seed in (1, 2, 3))
    volume_prev = kernel.volume(x_prev)
    tangent = kernel.evaluate(x, volume_prev, PRESSURE_PA, DT_S, tangent=True).tangent
    h = 1e-6

    def residual(y):
        return kernel.evaluate(y, volume_prev, PRESSURE_PA, DT_S, tangent=False).residual

    finite_difference = (residual(x + h * direction) - residual(x - h * direction)) / (2 * h)
    exact = tangent @ (reduction(spaces).T @ direction)
    assert np.linalg.norm(finite_difference - exact) < 1e-6 * np.linalg.norm(exact)


@pytest.mark.parametrize("formulation", [FiniteStrain, SmallStrain])
def test_kernel_equals_the_scikit_fem_forms_to_round_off(spaces, formulation):
    kernel = PoroelasticKernel(spaces, formulation)
    x, x_prev = _state(spaces, 4), _state(spaces, 5)
    evaluation = kernel.evaluate(x, kernel.volume(x_prev), PRESSURE_PA, DT_S, tangent=True)
    residual, tangent = reference_system(spaces, formulation, x, x_prev, PRESSURE_PA, DT_S)
    P = reduction(spaces)
    np.testing.assert_allclose(
        evaluation.residual_full, residual, rtol=0, atol=1e-12 * abs(residual).max()
    )
    reduced = (P.T @ tangent @ P).toarray()
    assert abs(evaluation.tangent.toarray() - reduced).max() < 1e-12 * abs(reduced).max()
