"""A fixed CSR sparsity pattern for the reduced tangent.

The pattern is built once from the element connectivity; each assembly only
sums element values into its data array. Keeping explicit zeros keeps the
pattern, so a solver may reuse its symbolic analysis across Newton iterations.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class SparsityPattern:
    """Maps element-matrix entries (full numbering) to the CSR data of the reduced matrix."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, reduced: np.ndarray, n_free: int):
        r, c = reduced[rows], reduced[cols]
        self._keep = (r >= 0) & (c >= 0)
        key = r[self._keep].astype(np.int64) * n_free + c[self._keep]
        unique, slot = np.unique(key, return_inverse=True)
        self._indices = (unique % n_free).astype(np.int32)
        counts = np.bincount(unique // n_free, minlength=n_free)
        self._indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        self.shape = (n_free, n_free)
        self.nnz = int(unique.size)
        # The summation as a 0/1 matrix (CSR data slot × element entry): one sparse product
        # per assembly, a fraction of the time of masking the values and a bincount.
        entries = np.flatnonzero(self._keep)
        self._sum = sp.csr_matrix(
            (np.ones(entries.size), (slot.ravel(), entries)), shape=(self.nnz, rows.size)
        )

    def assemble(self, values: np.ndarray) -> sp.csr_matrix:
        """The reduced matrix with ``values`` (one per entry given at construction) summed in."""
        data = self._sum @ values
        return sp.csr_matrix((data, self._indices, self._indptr), shape=self.shape)
