"""Taylor–Hood spaces on a section and the degree-of-freedom map of its constraints.

Displacement (u_R, u_Z) is P2, pore pressure P1 (stable in the undrained,
incompressible limit). The pressure lives on the tissue only: pressure
degrees of freedom that touch only skin triangles are removed, as are the
constrained ones. All constraints are homogeneous (u_R = 0, u_Z = 0, p = 0),
so one integer map from full to reduced unknowns expresses them all, and a
tie (a common axial displacement of a facet set) maps several full unknowns
to one reduced unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, FacetBasis

from simulator.section import Section

QUADRATURE_ORDER = 4
# Non-zero components of the axisymmetric displacement gradient in (R, Z, Θ).
COMPONENTS = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 2))
FIXED = -1


def axisymmetric_gradients(basis: Basis) -> np.ndarray:
    """H of every local displacement basis function, shape (12, 3, 3, elements, points).

    The in-plane block is scikit-fem's gradient; H_ΘΘ = φ_R / R.
    """
    radius = basis.global_coordinates()[0]
    H = np.zeros((len(basis.basis), 3, 3, *radius.shape))
    for a, (phi,) in enumerate(basis.basis):
        H[a, :2, :2] = phi.grad
        H[a, 2, 2] = np.asarray(phi)[0] / radius
    return H


_ROWS = np.array([c[0] for c in COMPONENTS])
_COLS = np.array([c[1] for c in COMPONENTS])


def pairs(tensor: np.ndarray) -> np.ndarray:
    """The five axisymmetric components of a (3, 3, ...) tensor: shape (5, ...)."""
    return np.asarray(tensor[_ROWS, _COLS])


def pairs_inner(tensor: np.ndarray) -> np.ndarray:
    """The axisymmetric components of the index pair after the first index: (n, 5, ...)."""
    return tensor[:, _ROWS, _COLS]


def gradient_matrix(grad_u: np.ndarray) -> np.ndarray:
    """(12, 3, 3, E, Q) → (E, 9 Q, 12), so that H of element values is a batched product."""
    n_a, _, _, n_e, n_q = grad_u.shape
    return np.ascontiguousarray(grad_u.transpose(3, 1, 2, 4, 0).reshape(n_e, 9 * n_q, n_a))


def pairs2(tensor: np.ndarray) -> np.ndarray:
    """The axisymmetric components of a (3, 3, 3, 3, ...) tensor: shape (5, 5, ...)."""
    return np.asarray(tensor[_ROWS[:, None], _COLS[:, None], _ROWS[None, :], _COLS[None, :]])


@dataclass(frozen=True)
class CellData:
    """Basis data at the cell quadrature points; weights include the axisymmetric R."""

    grad_u5: np.ndarray  # (12, 5, E, Q)
    grad_u_matrix: np.ndarray  # (E, 9 Q, 12): H of the element's unknowns, one product
    phi_p: np.ndarray  # (3, E, Q)
    grad_p: np.ndarray  # (3, 3, E, Q), Θ component zero
    weight: np.ndarray  # (E, Q): R dA
    tissue_weight: np.ndarray  # (E, Q): R dA in tissue, 0 in skin
    porous_weight: np.ndarray  # (E, Q): R dA where there is pore fluid, else 0
    u_dofs: np.ndarray  # (12, E)
    p_dofs: np.ndarray  # (3, E), full numbering
    mu: np.ndarray  # (E, 1)
    lam: np.ndarray
    mobility: np.ndarray


@dataclass(frozen=True)
class FacetData:
    """Basis data at the quadrature points of the loaded facets."""

    grad_u5: np.ndarray
    grad_u_matrix: np.ndarray  # (F, 9 Q, 12)
    phi_u: np.ndarray  # (12, 3, F, Q), Θ component zero
    normal: np.ndarray  # (3, F, Q)
    weight: np.ndarray  # (F, Q): R ds, times the share of the pressure the point carries
    u_dofs: np.ndarray  # (12, F)
    chamber: np.ndarray | None = None  # (chambers, F, Q): 1 where that chamber loads the point


@dataclass(frozen=True)
class Spaces:
    section: Section
    u_basis: Basis
    p_basis: Basis
    cells: CellData
    facets: FacetData
    reduced: np.ndarray  # full unknown -> reduced unknown or FIXED
    n_free: int
    drained_p: np.ndarray  # full indices of the drained pressure unknowns
    control_dof: int  # full index of u_R at the control point
    chamber_dofs: np.ndarray  # full index of u_R on the outer surface at each chamber's middle

    @property
    def n_full(self) -> int:
        return int(self.u_basis.N + self.p_basis.N)

    def expand(self, y: np.ndarray) -> np.ndarray:
        """Full unknowns from reduced ones; FIXED (−1) picks the appended zero."""
        return np.asarray(np.append(y, 0.0)[self.reduced])

    def restrict(self, r_full: np.ndarray) -> np.ndarray:
        """Reduced residual: the sum over the full unknowns each reduced one stands for."""
        keep = self.reduced >= 0
        return np.bincount(self.reduced[keep], weights=r_full[keep], minlength=self.n_free)


def _facet_data(section: Section) -> FacetData:
    fb = FacetBasis(
        section.mesh,
        ElementVector(ElementTriP2()),
        facets=section.loaded_facets,
        intorder=QUADRATURE_ORDER,
    )
    grad_u = axisymmetric_gradients(fb)
    phi = np.array([np.asarray(b[0]) for b in fb.basis])
    share = np.ones_like(fb.dx)
    z = fb.global_coordinates()[1]
    if section.load_taper_m is not None:
        start, end = section.load_taper_m
        share = np.clip((end - z) / (end - start), 0.0, 1.0)
    chamber = None
    if section.chambers_m is not None:
        # the tapered edge lies beyond the (last) chamber's band: that chamber's load too
        ends = [b for _, b in section.chambers_m]
        if section.load_taper_m is not None:
            ends[-1] = max(ends[-1], section.load_taper_m[1])
        chamber = np.array(
            [(z >= a) & (z <= b) for (a, _), b in zip(section.chambers_m, ends, strict=True)],
            dtype=float,
        )
    return FacetData(
        grad_u5=pairs_inner(grad_u),
        grad_u_matrix=gradient_matrix(grad_u),
        phi_u=np.concatenate([phi, np.zeros_like(phi[:, :1])], axis=1),
        normal=np.concatenate([fb.normals, np.zeros_like(fb.normals[:1])], axis=0),
        weight=fb.dx * fb.global_coordinates()[0] * share,
        u_dofs=fb.element_dofs,
        chamber=chamber,
    )


def _cell_data(section: Section, u_basis: Basis, p_basis: Basis) -> CellData:
    grad_u = axisymmetric_gradients(u_basis)
    weight = u_basis.dx * u_basis.global_coordinates()[0]
    grad_p2 = np.array([b[0].grad for b in p_basis.basis])
    tissue = section.is_tissue[:, None]
    porous = section.porous[:, None]
    return CellData(
        grad_u5=pairs_inner(grad_u),
        grad_u_matrix=gradient_matrix(grad_u),
        phi_p=np.array([np.asarray(b[0]) for b in p_basis.basis]),
        grad_p=np.concatenate([grad_p2, np.zeros_like(grad_p2[:, :1])], axis=1),
        weight=weight,
        tissue_weight=weight * tissue,
        porous_weight=weight * porous,
        u_dofs=u_basis.element_dofs,
        p_dofs=p_basis.element_dofs + u_basis.N,
        mu=section.shear_modulus_pa[:, None],
        lam=section.lame_pa[:, None],
        mobility=section.mobility[:, None],
    )


def _reduced_map(section: Section, u_basis: Basis, p_basis: Basis) -> tuple[np.ndarray, int]:
    n_u = u_basis.N
    fixed = np.zeros(n_u + p_basis.N, dtype=bool)
    fixed[u_basis.get_dofs(section.radial_fixed_facets).all("u^1")] = True
    fixed[u_basis.get_dofs(section.axial_fixed_facets).all("u^2")] = True
    fixed[n_u + p_basis.get_dofs(section.drained_facets).all()] = True
    tissue_p = np.unique(p_basis.element_dofs[:, section.porous])
    skin_only = np.setdiff1d(np.arange(p_basis.N), tissue_p)
    fixed[n_u + skin_only] = True
    owner = np.arange(fixed.size)
    tied = u_basis.get_dofs(section.axial_tie_facets).all("u^2")
    if tied.size:
        owner[tied] = tied[0]
    free_owners = np.unique(owner[~fixed])
    reduced = np.full(fixed.size, FIXED)
    reduced[~fixed] = np.searchsorted(free_owners, owner[~fixed])
    return reduced, int(free_owners.size)


def _control_dof(section: Section, u_basis: Basis, point_m: tuple[float, float]) -> int:
    distance = np.linalg.norm(section.mesh.p - np.array(point_m)[:, None], axis=0)
    return int(u_basis.nodal_dofs[0, np.argmin(distance)])


def _chamber_dofs(section: Section, u_basis: Basis) -> np.ndarray:
    if section.chambers_m is None:
        return np.array([_control_dof(section, u_basis, section.control_point_m)])
    r = section.control_point_m[0]
    return np.array(
        [_control_dof(section, u_basis, (r, 0.5 * (a + b))) for a, b in section.chambers_m]
    )


def build_spaces(section: Section) -> Spaces:
    """Bases, quadrature data and constraint map of a section."""
    u_basis = Basis(section.mesh, ElementVector(ElementTriP2()), intorder=QUADRATURE_ORDER)
    p_basis = Basis(section.mesh, ElementTriP1(), intorder=QUADRATURE_ORDER)
    reduced, n_free = _reduced_map(section, u_basis, p_basis)
    return Spaces(
        section=section,
        u_basis=u_basis,
        p_basis=p_basis,
        cells=_cell_data(section, u_basis, p_basis),
        facets=_facet_data(section),
        reduced=reduced,
        n_free=n_free,
        drained_p=u_basis.N + p_basis.get_dofs(section.drained_facets).all(),
        control_dof=_control_dof(section, u_basis, section.control_point_m),
        chamber_dofs=_chamber_dofs(section, u_basis),
    )
