"""Sparse direct LU factorisations of the reduced tangent.

Two back ends behind one interface (``factorise(matrix)``, ``solve(rhs)``):

* PARDISO (pypardiso, when importable) on one solver handle: every tangent
  shares the fixed sparsity pattern, so the symbolic analysis runs once and
  each new tangent is only refactorised numerically — about 4× faster than
  SuperLU at the default mesh. A handle is costly to create (pypardiso
  searches for the MKL library each time), so it pays where a tangent is
  refactorised many times;
* SuperLU with the COLAMD ordering (an order of magnitude faster here than
  the default ordering): the fallback, and the choice for a matrix that is
  factorised once and then only back-substituted. It pivots on the diagonal
  (see ``SuperLU``), and falls back to threshold pivoting where that is not
  backward stable.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:
    import pypardiso
except ImportError:  # the simulator works without it, only slower
    pypardiso = None

_ANALYSE, _FACTORISE, _SOLVE, _RELEASE = 11, 22, 33, -1
PARDISO_MIN_UNKNOWNS = 6000


BACKWARD_ERROR = 1e-10  # diagonal pivots are kept while they solve this accurately


def backward_error(matrix: sp.csc_matrix, x: np.ndarray, rhs: np.ndarray) -> float:
    """The componentwise backward error of x as a solution of A x = b (Oettli and Prager,
    1964): max_i |A x − b|_i / (|A| |x| + |b|)_i, the relative change of the entries of A
    and b that makes x exact, row by row, so that rows of any unit count alike."""
    scale = abs(matrix) @ np.abs(x) + np.abs(rhs)
    residual = np.abs(matrix @ x - rhs)
    with np.errstate(invalid="ignore", divide="ignore"):
        return float(np.max(np.where(scale > 0, residual / scale, residual), initial=0.0))


class SuperLU:
    """SuperLU with COLAMD; each factorisation starts afresh.

    The tangent is a saddle-point matrix whose force and volume rows differ in scale by
    ~1e12. Threshold pivoting then takes displacement entries as pivots of pressure
    columns and leaves the mass rows with a backward error of ~1e-6; pivots on the
    diagonal of COLAMD's ordering of the symmetric pattern solve them to round-off
    (~1e-15) here, with a quarter less fill, in about 60 % of the factorisation time and
    a third of the solve time. The first solve after each factorisation measures its
    backward error; beyond BACKWARD_ERROR, or where a diagonal pivot is zero, the matrix
    is factorised again with threshold pivoting, as SuperLU does by default.
    """

    backend = "superlu"

    def __init__(self) -> None:
        self._lu: Any = None
        self._matrix: sp.csc_matrix | None = None
        self._checked = True

    def factorise(self, matrix: sp.csr_matrix) -> None:
        self._matrix = csc = matrix.tocsc()
        try:
            self._lu = spla.splu(
                csc,
                permc_spec="COLAMD",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
            self._checked = False
        except RuntimeError:  # a zero diagonal pivot
            self._threshold_pivoting(csc)

    def _threshold_pivoting(self, matrix: sp.csc_matrix) -> None:
        self._lu = spla.splu(matrix, permc_spec="COLAMD")
        self._checked = True

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self._lu is None or self._matrix is None:
            raise RuntimeError("solve before factorise")
        x = np.asarray(self._lu.solve(rhs))
        if not self._checked:
            self._checked = True
            if backward_error(self._matrix, x, rhs) > BACKWARD_ERROR:
                self._threshold_pivoting(self._matrix)
                x = np.asarray(self._lu.solve(rhs))
        return x

    def release(self) -> None:
        self._lu = None
        self._matrix = None


class PardisoLU:
    """PARDISO on one handle, with the symbolic analysis of the first matrix reused.

    Every matrix given to ``factorise`` must have the sparsity pattern of the first.
    """

    backend = "pardiso"

    def __init__(self) -> None:
        self._solver = pypardiso.PyPardisoSolver()
        self._solver.set_iparm(12, 0)  # CSR input, not transposed
        self._matrix: sp.csr_matrix | None = None

    def _call(self, phase: int, matrix: sp.csr_matrix, rhs: np.ndarray) -> np.ndarray:
        self._solver.set_phase(phase)
        # pypardiso's public calls always re-run the analysis; its low-level call does not.
        return np.asarray(self._solver._call_pardiso(matrix, np.asfortranarray(rhs, dtype=float)))

    def factorise(self, matrix: sp.csr_matrix) -> None:
        empty = np.zeros((matrix.shape[0], 1))
        if self._matrix is None:
            self._call(_ANALYSE, matrix, empty)
        self._matrix = matrix
        self._call(_FACTORISE, matrix, empty)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self._matrix is None:
            raise RuntimeError("PardisoLU.solve called before factorise")
        return self._call(_SOLVE, self._matrix, rhs[:, None])[:, 0]

    def release(self) -> None:
        """Free PARDISO's memory for this handle."""
        if self._matrix is not None:
            self._call(_RELEASE, self._matrix, np.zeros((self._matrix.shape[0], 1)))
            self._matrix = None


def refactorising_lu(unknowns: int) -> PardisoLU | SuperLU:
    """The faster back end for a tangent of this size refactorised many times on one pattern.

    Measured on the chamber section (refactorisation + solve): at 2.7k unknowns SuperLU
    12 ms + 0.3 ms, PARDISO 4–8 ms + 2–4 ms (its threaded solve dominates, and a Newton
    step solves several times per factorisation); at 10k unknowns SuperLU 116 ms + 3 ms,
    PARDISO 12 ms + 5 ms.
    """
    if pypardiso is not None and unknowns >= PARDISO_MIN_UNKNOWNS:
        return PardisoLU()
    return SuperLU()
