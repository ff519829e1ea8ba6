"""Newton's method for one backward-Euler step, with factorisation reuse and a line search.

The tangent is factorised only when needed: a constant tangent (the linear
formulation) is factorised once per time-step size; otherwise the last
factorisation is kept while it still contracts the residual quickly (a
modified Newton iteration) and refreshed at the current iterate when it does
not. A fresh tangent that fails to reduce the residual triggers a
backtracking line search. Convergence needs both the momentum and the mass
residual below an absolute floor or a relative reduction, because the
residual stalls at round-off well above zero. A tangent is assembled at an iterate whose
residual is already known, from that evaluation's own intermediate quantities.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from simulator.errors import SimulatorError
from simulator.kernel import Evaluation
from simulator.linear_solver import PardisoLU, SuperLU, refactorising_lu

LU = PardisoLU | SuperLU
Evaluate = Callable[[np.ndarray, bool], Evaluation]

RELATIVE_TOLERANCE = 1e-9
MAX_ITERATIONS = 25
STALE_CONTRACTION = 0.25  # a reused factorisation must cut the residual at least this much
MAX_BACKTRACKS = 6


class NotConvergedError(SimulatorError):
    """Newton did not converge in this step; the caller may cut the step. ``norms`` are the
    momentum (N per radian) and mass (m³ per radian) residuals it was left with."""

    def __init__(self, message: str, norms: np.ndarray):
        super().__init__(message)
        self.norms = (float(norms[0]), float(norms[1]))


class SingularSystemError(SimulatorError):
    """The tangent cannot be factorised: a part of the section is not held (a rigid-body
    motion the boundary switches leave free) or the tissue has collapsed."""


@dataclass
class SolverStats:
    """Work counters of a simulation (wall seconds per activity)."""

    newton_iterations: int = 0
    factorisations: int = 0
    solves: int = 0
    assembly_s: float = 0.0
    factorisation_s: float = 0.0
    solve_s: float = 0.0


@dataclass(frozen=True)
class Tolerances:
    """Absolute floors of the momentum (N per radian) and mass (m³ per radian) residuals."""

    force: float
    volume: float
    n_force: int  # the first n_force reduced unknowns are displacements
    unknowns: int


def step_key(dt: float) -> float:
    """Step sizes equal to 9 digits share a factorisation (they differ by round-off only)."""
    return float(f"{dt:.9g}")


def _norms(r: np.ndarray, tol: Tolerances) -> np.ndarray:
    return np.array([np.linalg.norm(r[: tol.n_force]), np.linalg.norm(r[tol.n_force :])])


def _converged(norms: np.ndarray, initial: np.ndarray, tol: Tolerances) -> bool:
    floors = np.maximum([tol.force, tol.volume], RELATIVE_TOLERANCE * initial)
    return bool(np.all(norms <= floors))


def _merit(norms: np.ndarray, tol: Tolerances) -> float:
    return float(np.hypot(norms[0] / tol.force, norms[1] / tol.volume))


class NewtonSolver:
    """Solves r(x) = 0 for one step; ``evaluate(x, tangent)`` returns an Evaluation."""

    def __init__(self, tolerances: Tolerances, constant_tangent: bool, stats: SolverStats):
        self.tol = tolerances
        self.constant = constant_tangent
        self.stats = stats
        self._by_step: dict[float, SuperLU] = {}
        self._lu: LU | None = None if constant_tangent else refactorising_lu(tolerances.unknowns)
        self._lu_dt: float | None = None

    def release(self) -> None:
        """Free the factorisations."""
        for lu in [*self._by_step.values(), self._lu]:
            if lu is not None:
                lu.release()
        self._by_step.clear()
        self._lu_dt = None

    def _evaluate(self, evaluate: Evaluate, x: np.ndarray, tangent: bool) -> Evaluation:
        start = time.perf_counter()
        with np.errstate(invalid="ignore", divide="ignore"):  # NaN: an inverted trial state
            result = evaluate(x, tangent)
        self.stats.assembly_s += time.perf_counter() - start
        return result

    def _tangent(self, current: Evaluation) -> sp.csr_matrix:
        start = time.perf_counter()
        with np.errstate(invalid="ignore", divide="ignore"):
            matrix = current.tangent_matrix()
        self.stats.assembly_s += time.perf_counter() - start
        return matrix

    def _factorise(self, lu: LU, matrix: sp.csr_matrix) -> None:
        start = time.perf_counter()
        try:
            lu.factorise(matrix)
        except RuntimeError as error:  # SuperLU: "Factor is exactly singular"
            raise SingularSystemError(
                f"the linear system is singular ({error}): part of the section is free to "
                "move without resistance, or the tissue has collapsed"
            ) from None
        self.stats.factorisation_s += time.perf_counter() - start
        self.stats.factorisations += 1

    def _factor_for(self, current: Evaluation, dt: float, need_fresh: bool) -> tuple[LU, bool]:
        """The factorisation to use at the iterate evaluated as ``current``, and whether it
        was made there."""
        key = step_key(dt)
        if self.constant:
            if key not in self._by_step:
                self._by_step[key] = SuperLU()
                self._factorise(self._by_step[key], self._tangent(current))
            return self._by_step[key], True
        if self._lu is None:
            raise RuntimeError("a constant-tangent solver has no refactorising LU")
        if self._lu_dt == key and not need_fresh:
            return self._lu, False
        self._factorise(self._lu, self._tangent(current))
        self._lu_dt = key
        return self._lu, True

    def _solve(self, lu: LU, rhs: np.ndarray) -> np.ndarray:
        start = time.perf_counter()
        dx = lu.solve(rhs)
        self.stats.solve_s += time.perf_counter() - start
        self.stats.solves += 1
        return np.asarray(dx)

    def solve(
        self,
        evaluate: Evaluate,
        expand: Callable[[np.ndarray], np.ndarray],
        x0: np.ndarray,
        dt: float,
    ) -> tuple[np.ndarray, Evaluation]:
        """Converged full unknowns and their evaluation, starting from full unknowns ``x0``."""
        x = x0
        current = self._evaluate(evaluate, x, False)
        norms = initial = _norms(current.residual, self.tol)
        need_fresh = False
        for _ in range(MAX_ITERATIONS):
            if _converged(norms, initial, self.tol):
                return x, current
            self.stats.newton_iterations += 1
            lu, fresh = self._factor_for(current, dt, need_fresh)
            dx = expand(self._solve(lu, -current.residual))
            step, trial = 1.0, None
            for _ in range(MAX_BACKTRACKS):
                trial = self._evaluate(evaluate, x + step * dx, False)
                trial_norms = _norms(trial.residual, self.tol)
                improved = _merit(trial_norms, self.tol) < _merit(norms, self.tol)
                if improved or not fresh:
                    break
                step *= 0.5
            contraction = _merit(trial_norms, self.tol) / max(_merit(norms, self.tol), 1e-300)
            need_fresh = contraction > STALE_CONTRACTION
            if not improved and fresh:
                raise NotConvergedError("the line search found no decrease of the residual", norms)
            if improved and trial is not None:
                x, current, norms = x + step * dx, trial, trial_norms
        if _converged(norms, initial, self.tol):
            return x, current
        raise NotConvergedError(f"Newton did not converge in {MAX_ITERATIONS} iterations", norms)
