"""Vectorised residual and tangent of the poroelastic section over scikit-fem's basis data.

Unknowns x = [u (P2, scikit-fem's vector numbering), p (P1)]. With the test
functions (δu, δp), quadrature weight R dA (axisymmetric), and formulation
quantities from ``simulator.constitutive`` (METHOD.md section 6):

    r_u = ∫ (P'(F) − p J F⁻ᵀ) : Grad δu  R dA  +  P(t) ∫_loaded J F⁻ᵀ N · δu  R ds
    r_p = −∫ (J + S p − J_n − S p_n) δp R dA  −  Δt ∫ (k(J)/η) Grad δp · J C⁻¹ Grad p  R dA

(the mass balance J̇ + S ṗ + Div Q = 0, Q = −(k(J)/η) J C⁻¹ Grad p, by backward
Euler and multiplied by −Δt, which makes the undrained coupling symmetric). The
switches of ``Physics`` replace J F⁻ᵀ N in the load by N (a dead load), J C⁻¹ by
the identity (Darcy's law in the reference configuration), k(J) = k₀ by a
strain-dependent law, and S = 0 (incompressible fluid) by φ/K_f. The tangent is
the exact derivative of the residual.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from simulator.constitutive import Formulation, Kinematics, SmallStrain
from simulator.pattern import SparsityPattern
from simulator.physics import Physics, permeability_factor
from simulator.spaces import CellData, Spaces, pairs, pairs_inner


@dataclass(frozen=True)
class Evaluation:
    """The residual at one state and its tangent, if asked for; ``linearise()`` assembles
    the tangent at that state afterwards from the quantities the residual already computed
    (Newton decides that it needs a fresh tangent only once it has seen the residual)."""

    residual_full: np.ndarray
    residual: np.ndarray
    tangent: sp.csr_matrix | None
    linearise: Callable[[], sp.csr_matrix] | None = field(default=None, repr=False, compare=False)
    dilatation: np.ndarray | None = None  # J − 1 (linear: tr ε) at the cell quadrature points

    def tangent_matrix(self) -> sp.csr_matrix:
        """The tangent at this state: the one assembled with the residual, or assembled now."""
        if self.tangent is not None:
            return self.tangent
        if self.linearise is None:
            raise ValueError("this evaluation cannot give its tangent")
        return self.linearise()


def _point_major(tensor: np.ndarray) -> np.ndarray:
    """A (..., E, Q) field laid out (E, Q, ...), contiguous: batched matrix products over the
    points then run in BLAS, several times faster than einsum on these small blocks."""
    return np.ascontiguousarray(np.moveaxis(tensor, (-2, -1), (0, 1)))


@dataclass(frozen=True)
class PointMajorCells:
    """The constant cell basis data of ``CellData`` laid out point-major once, so that no
    evaluation transposes it again."""

    grad_u: np.ndarray  # (E, Q, 5, 12): the five components of H of every unknown
    grad_u_stacked: np.ndarray  # (E, 5 Q, 12): the same, the points stacked
    grad_u_rows: np.ndarray  # (E, 12, 5 Q): its transpose, the test side of element vectors
    grad_p: np.ndarray  # (E, Q, 3, 3): Grad φ_a (row a)
    phi_p: np.ndarray  # (E, Q, 3)
    u_dofs: np.ndarray  # (E · 12): the element vectors' unknowns in their (E, 12) order

    @classmethod
    def of(cls, cells: CellData) -> PointMajorCells:
        grad_u = _point_major(cells.grad_u5).transpose(0, 1, 3, 2)
        n_e, n_q = grad_u.shape[:2]
        stacked = np.ascontiguousarray(grad_u).reshape(n_e, 5 * n_q, -1)
        return cls(
            grad_u=np.ascontiguousarray(grad_u),
            grad_u_stacked=stacked,
            grad_u_rows=np.ascontiguousarray(stacked.transpose(0, 2, 1)),
            grad_p=_point_major(cells.grad_p),
            phi_p=_point_major(cells.phi_p),
            u_dofs=np.ascontiguousarray(cells.u_dofs.T).ravel(),
        )


def _block_entries(rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every entry of element blocks laid out as (element, a, b)."""
    n_a, n_b = rows.shape[0], cols.shape[0]
    r = np.broadcast_to(rows.T[:, :, None], (rows.shape[1], n_a, n_b))
    c = np.broadcast_to(cols.T[:, None, :], (cols.shape[1], n_a, n_b))
    return r.ravel(), c.ravel()


class PoroelasticKernel:
    """Residual and tangent assembly of one formulation on one set of spaces."""

    def __init__(
        self,
        spaces: Spaces,
        formulation: Formulation,
        physics: Physics | None = None,
        porosity: float = 0.05,
    ):
        self.spaces = spaces
        self.formulation = formulation
        self.physics = physics or Physics()
        self.porosity = porosity
        bulk = self.physics.fluid_bulk_modulus_pa
        self.storage = 0.0 if bulk is None else porosity / bulk
        # a dead load, or Darcy's law in the reference frame: the small-strain forms
        self._load: Formulation = SmallStrain if self.physics.load == "dead" else formulation
        self._darcy: Formulation = SmallStrain if self.physics.darcy == "reference" else formulation
        c, f = spaces.cells, spaces.facets
        blocks = [
            _block_entries(c.u_dofs, c.u_dofs),
            _block_entries(c.u_dofs, c.p_dofs),
            _block_entries(c.p_dofs, c.u_dofs),
            _block_entries(c.p_dofs, c.p_dofs),
            _block_entries(f.u_dofs, f.u_dofs),
        ]
        rows = np.concatenate([b[0] for b in blocks])
        cols = np.concatenate([b[1] for b in blocks])
        self.pattern = SparsityPattern(rows, cols, spaces.reduced, spaces.n_free)
        self._points = PointMajorCells.of(c)

    def cell_gradient(self, x: np.ndarray) -> np.ndarray:
        """H at the cell quadrature points."""
        c = self.spaces.cells
        return _gradient(c.grad_u_matrix, x[c.u_dofs])

    @property
    def constant_tangent(self) -> bool:
        """Whether the tangent is the same at every state (the linear formulation)."""
        return self.formulation is SmallStrain and not self.physics.strain_dependent

    def dilatation(self, x: np.ndarray) -> np.ndarray:
        """J − 1 (linear: tr ε) at the cell quadrature points."""
        fm = self.formulation
        return np.asarray(fm.volume(fm.axisymmetric_kinematics(self.cell_gradient(x))))

    def volume(self, x: np.ndarray, dilatation: np.ndarray | None = None) -> np.ndarray:
        """The fluid content J − 1 + S p (linear: tr ε + S p) at the cell quadrature points;
        ``dilatation``: J − 1 at x where already known (an evaluation's)."""
        content = self.dilatation(x) if dilatation is None else dilatation
        if self.storage:
            c = self.spaces.cells
            content = content + self.storage * np.einsum("aEQ,aE->EQ", c.phi_p, x[c.p_dofs])
        return content

    def _permeability(self, k: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        return permeability_factor(self.physics, 1.0 + self.formulation.volume(k), self.porosity)

    def load_weight(self, pressure_pa: float | np.ndarray) -> np.ndarray:
        """P R ds at the loaded facets' quadrature points: one pressure on every loaded facet,
        or one per chamber (an array) on that chamber's band."""
        fa = self.spaces.facets
        pressure = np.asarray(pressure_pa, dtype=float)
        if pressure.ndim == 0:
            return np.asarray(pressure * fa.weight)
        if fa.chamber is None or fa.chamber.shape[0] != pressure.size:
            raise ValueError("one pressure per chamber of the section is needed")
        return np.asarray(np.tensordot(pressure, fa.chamber, axes=1) * fa.weight)

    def evaluate(
        self,
        x: np.ndarray,
        volume_prev: np.ndarray,
        pressure_pa: float | np.ndarray,
        dt: float,
        tangent: bool,
    ) -> Evaluation:
        """Residual (and tangent) at full unknowns ``x``; ``volume_prev`` = J_n − 1."""
        fm, c, fa, n_full = (
            self.formulation,
            self.spaces.cells,
            self.spaces.facets,
            self.spaces.n_full,
        )
        k = fm.axisymmetric_kinematics(self.cell_gradient(x))
        pe = x[c.p_dofs]
        p = np.einsum("aEQ,aE->EQ", c.phi_p, pe) * (c.porous_weight > 0)
        g = np.einsum("aiEQ,aE->iEQ", c.grad_p, pe)
        G = fm.cofactor(k)
        factor, d_factor = self._permeability(k)
        mobility = self._darcy.mobility(k) * factor
        tw, kw = c.porous_weight, c.porous_weight * c.mobility
        total_stress = _point_major(pairs(fm.stress(k, c.mu, c.lam) - p * G) * c.weight)
        n_e = total_stress.shape[0]
        r_u = self._points.grad_u_rows @ total_stress.reshape(n_e, -1, 1)
        flux = np.einsum("ijEQ,jEQ->iEQ", mobility, g) * (dt * kw)
        dilatation = fm.volume(k)
        content = dilatation + self.storage * p
        r_p = -np.einsum("aEQ,EQ->aE", c.phi_p, (content - volume_prev) * tw) - np.einsum(
            "aiEQ,iEQ->aE", c.grad_p, flux
        )
        kf = self._load.axisymmetric_kinematics(_gradient(fa.grad_u_matrix, x[fa.u_dofs]))
        load_weight = self.load_weight(pressure_pa)
        load = np.einsum("ijFQ,jFQ->iFQ", self._load.cofactor(kf), fa.normal) * load_weight
        r_f = np.einsum("aiFQ,iFQ->aF", fa.phi_u, load)
        r_full = (
            np.bincount(self._points.u_dofs, r_u.ravel(), n_full)
            + np.bincount(c.p_dofs.ravel(), r_p.ravel(), n_full)
            + np.bincount(fa.u_dofs.ravel(), r_f.ravel(), n_full)
        )

        def linearise() -> sp.csr_matrix:
            return self._tangent(k, kf, p, g, G, (factor, d_factor), mobility, load_weight, dt)

        matrix = linearise() if tangent else None
        residual = self.spaces.restrict(r_full)
        return Evaluation(r_full, residual, matrix, linearise, dilatation=np.asarray(dilatation))

    def _tangent(
        self,
        k: Kinematics,
        kf: Kinematics,
        p: np.ndarray,
        g: np.ndarray,
        G: np.ndarray,
        factors: tuple[np.ndarray, np.ndarray],
        mobility: np.ndarray,
        load_weight: np.ndarray,
        dt: float,
    ) -> sp.csr_matrix:
        fm, c, fa, pm = self.formulation, self.spaces.cells, self.spaces.facets, self._points
        tw, kw = c.porous_weight, c.porous_weight * c.mobility
        A = fm.total_stress_tangent5(k, c.mu, c.lam, p) * c.weight
        G5 = pairs(G)
        factor, d_factor = factors
        # ∂(q · s(J) K g)/∂F = s ∂(q · K g)/∂F + s'(J) (q · K g) ∂J/∂F, with ∂J/∂F = G
        flux_tangent = self._darcy.mobility_tangent5(k, g) * factor
        if self.physics.strain_dependent:
            kg = np.einsum("ijEQ,jEQ->iEQ", self._darcy.mobility(k), g)
            flux_tangent = flux_tangent + (kg * d_factor)[:, None] * G5[None]
        n_e, n_q = tw.shape
        # Element blocks (E, a, b) as batched products over the points; the Biot coupling
        # -∫ G : Grad δu p̂ and its transpose share one block.
        k_uu = pm.grad_u_rows @ (_point_major(A) @ pm.grad_u).reshape(n_e, 5 * n_q, -1)
        coupling = _point_major(G5 * tw)[..., None] * pm.phi_p[:, :, None, :]
        k_up = -(pm.grad_u_rows @ coupling.reshape(n_e, 5 * n_q, -1))
        seepage = (pm.grad_p @ _point_major(flux_tangent)) * _point_major(dt * kw)[..., None, None]
        seepage_rows = np.ascontiguousarray(seepage.transpose(0, 2, 1, 3)).reshape(n_e, 3, -1)
        k_pu = k_up.transpose(0, 2, 1) - seepage_rows @ pm.grad_u_stacked
        darcy = _point_major(mobility * (dt * kw))
        k_pp = -(pm.grad_p @ darcy @ pm.grad_p.transpose(0, 1, 3, 2)).sum(axis=1)
        if self.storage:
            stored = pm.phi_p * _point_major(self.storage * tw)[..., None]
            k_pp = k_pp - np.einsum("EQa,EQb->Eab", stored, pm.phi_p)
        dGN = np.einsum("ijklFQ,jFQ->iklFQ", self._load.cofactor_tangent(kf), fa.normal)
        k_f = _contract(fa.phi_u, _apply(pairs_inner(dGN) * load_weight, fa.grad_u5))
        values = np.concatenate([m.ravel() for m in (k_uu, k_up, k_pu, k_pp, k_f)])
        return self.pattern.assemble(values)


def _gradient(matrix: np.ndarray, values: np.ndarray) -> np.ndarray:
    """H (3, 3, E, Q) from the (E, 9 Q, 12) gradient matrix and element values (12, E)."""
    n_e = matrix.shape[0]
    H = (matrix @ values.T[:, :, None]).reshape(n_e, 3, 3, -1).transpose(1, 2, 0, 3)
    return np.ascontiguousarray(H)  # what follows runs on contiguous memory


def _apply(A: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """A_ij φ_b,j for every basis function b: (b, i, E, Q), as batched matrix products (a
    fraction of einsum's time on these small blocks)."""
    product = np.moveaxis(A, (0, 1), (-2, -1)) @ np.moveaxis(phi, (0, 1), (-1, -2))
    return np.asarray(np.moveaxis(product, (-1, -2), (0, 1)))


def _contract(test: np.ndarray, trial: np.ndarray) -> np.ndarray:
    """Element matrices Σ_Q test_a,i trial_b,i: (E, a, b), as one batched matrix product."""
    n_a, n_i, n_e, n_q = test.shape
    trial = np.broadcast_to(trial, (trial.shape[0], n_i, n_e, n_q))
    left = test.transpose(2, 0, 1, 3).reshape(n_e, n_a, n_i * n_q)
    right = trial.transpose(2, 1, 3, 0).reshape(n_e, n_i * n_q, trial.shape[0])
    return np.asarray(left @ right)
