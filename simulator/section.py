"""The discretised axisymmetric (R, Z) section and its boundary conditions (METHOD.md section 6).

A section is everything the formulations need to know about a problem: the
triangle mesh in reference coordinates, the material of each triangle, which
boundary facets carry the chamber pressure, and which are held radially,
axially, drained or tied to a common axial displacement.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from skfem import MeshTri

from simulator.errors import SimulatorError
from simulator.materials import Skin, Tissue, lame_parameters
from simulator.physics import Physics

MESH_LEVELS = {"coarse": 0.5, "default": 1.0, "fine": 2.0}

# Element counts of the default mesh: tissue layer radially, skin radially,
# loaded length axially, unloaded drainage length axially.
_DEFAULT_DIVISIONS = (8, 1, 24, 8)


@dataclass(frozen=True)
class Section:
    """A meshed axisymmetric section; every facet array holds mesh facet indices."""

    mesh: MeshTri
    shear_modulus_pa: np.ndarray
    lame_pa: np.ndarray
    mobility: np.ndarray
    is_tissue: np.ndarray
    loaded_facets: np.ndarray
    radial_fixed_facets: np.ndarray
    axial_fixed_facets: np.ndarray
    drained_facets: np.ndarray
    axial_tie_facets: np.ndarray
    control_point_m: tuple[float, float]
    # Triangles that carry pore fluid (None: the tissue), and the Z range over which the
    # chamber pressure falls linearly to zero (None: the loaded facets carry it in full).
    is_porous: np.ndarray | None = None
    load_taper_m: tuple[float, float] | None = None
    # The (Z₀, Z₁) band of the outer surface each chamber loads, distal first (None: the
    # loaded facets form one chamber).
    chambers_m: tuple[tuple[float, float], ...] | None = None

    @property
    def porous(self) -> np.ndarray:
        return self.is_tissue if self.is_porous is None else self.is_porous


def boundary_facets(mesh: MeshTri, test: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Boundary facets whose midpoint (R, Z) satisfies ``test``."""
    midpoints = mesh.p[:, mesh.facets].mean(axis=1)
    return np.intersect1d(np.flatnonzero(test(midpoints)), mesh.boundary_facets())


def element_materials(
    mesh: MeshTri,
    is_tissue: np.ndarray,
    tissue: Tissue,
    skin: Skin | None,
    skin_mobility: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-triangle shear modulus, Lamé λ and Darcy mobility (``skin_mobility`` in the skin)."""
    mu_t, lam_t = lame_parameters(tissue.youngs_modulus_pa, tissue.poisson_ratio)
    mu_s, lam_s = lame_parameters(skin.youngs_modulus_pa, skin.poisson_ratio) if skin else (0, 0)
    mu = np.where(is_tissue, mu_t, mu_s)
    lam = np.where(is_tissue, lam_t, lam_s)
    mobility = np.where(is_tissue, tissue.mobility_m2_per_pa_s, skin_mobility)
    return mu, lam, mobility


def _nodes(start: float, stop: float, divisions: int) -> np.ndarray:
    return np.linspace(start, stop, max(int(divisions), 1) + 1)


def chamber_section(
    *,
    outer_radius_m: float,
    core_radius_m: float,
    loaded_half_length_m: float,
    drainage_length_m: float,
    tissue: Tissue,
    skin: Skin | None,
    mesh: str = "default",
    physics: Physics | None = None,
) -> Section:
    """The limb section of the chamber test (METHOD.md section 6): ``limb_section`` with one
    chamber over 0 ≤ Z ≤ B."""
    return limb_section(
        outer_radius_m=outer_radius_m,
        core_radius_m=core_radius_m,
        chambers_m=((0.0, loaded_half_length_m),),
        drainage_length_m=drainage_length_m,
        tissue=tissue,
        skin=skin,
        mesh=mesh,
        physics=physics,
    )


def axial_nodes(chambers_m: tuple[tuple[float, float], ...], scale: float) -> np.ndarray:
    """Z nodes over the chambers and the gaps between them: the default mesh's loaded
    divisions shared among the chambers (an even number each, so that a node lies at every
    chamber's middle), gaps at about the chambers' element length."""
    n_loaded = round(_DEFAULT_DIVISIONS[2] * scale)
    per_chamber = max(2, round(n_loaded / len(chambers_m)))
    per_chamber += per_chamber % 2
    mean_width = float(np.mean([b - a for a, b in chambers_m]))
    pieces, previous_end = [np.zeros(1)], 0.0
    for start, stop in chambers_m:
        if start > previous_end:
            gap = max(1, int(np.ceil((start - previous_end) / (mean_width / per_chamber) - 1e-9)))
            pieces.append(_nodes(previous_end, start, gap)[1:])
        pieces.append(_nodes(start, stop, per_chamber)[1:])
        previous_end = stop
    return np.concatenate(pieces)


def limb_section(
    *,
    outer_radius_m: float,
    core_radius_m: float,
    chambers_m: tuple[tuple[float, float], ...],
    drainage_length_m: float,
    tissue: Tissue,
    skin: Skin | None,
    mesh: str = "default",
    physics: Physics | None = None,
) -> Section:
    """The limb section under chambers laid distal to proximal from Z = 0 (METHOD.md
    section 6).

    By default (``Physics()``): core R = R_0: radial displacement zero, sliding free, no
    flow. Z = 0: no axial displacement, no flow. Z = L (the last chamber's proximal edge
    plus the drainage length b): drained, the only way out. Outer surface R = R_e: each
    chamber's pressure over its band, traction-free elsewhere, no flow through the skin.
    The control point is the outer surface at the middle of the first chamber (Z = B/2 for
    the chamber test). The switches of ``physics`` bond the core, drain Z = 0, drain the
    unloaded surface, give the skin pore fluid or taper the load edge (one chamber only).
    """
    physics = physics or Physics()
    if mesh not in MESH_LEVELS:
        raise SimulatorError(f"mesh must be one of {sorted(MESH_LEVELS)}, got {mesh!r}")
    if physics.load_edge_m > 0 and len(chambers_m) > 1:
        raise SimulatorError("a tapered load edge is modelled for one chamber only")
    R_e, R_0, B = outer_radius_m, core_radius_m, chambers_m[-1][1]
    L = B + drainage_length_m
    skin_m = skin.thickness_m if skin else 0.0
    if not R_e - R_0 > skin_m:
        raise SimulatorError(
            f"the skin ({skin_m * 1e3:g} mm) must be thinner than the tissue layer "
            f"R_e − R_0 = {(R_e - R_0) * 1e3:g} mm"
        )
    scale = MESH_LEVELS[mesh]
    n_tissue, n_skin, _, n_free = (round(n * scale) for n in _DEFAULT_DIVISIONS)
    r = _nodes(R_0, R_e - skin_m, n_tissue)
    if skin:
        r = np.concatenate([r, _nodes(R_e - skin_m, R_e, n_skin)[1:]])
    z = np.concatenate([axial_nodes(chambers_m, scale), _nodes(B, L, n_free)[1:]])
    m = MeshTri.init_tensor(r, z)
    tol = 1e-9 * R_e
    is_tissue = m.p[0, m.t].mean(axis=0) < R_e - skin_m
    skin_fluid = physics.skin_fluid if skin else "none"
    skin_mobility = tissue.mobility_m2_per_pa_s if skin_fluid == "permeable" else 0.0
    mu, lam, mobility = element_materials(m, is_tissue, tissue, skin, skin_mobility)
    is_porous = is_tissue | (skin_fluid != "none")
    edge = physics.load_edge_m
    bands = tuple((a, b + edge / 2.0) for a, b in chambers_m)
    drained = boundary_facets(m, lambda x: x[1] > L - tol)
    if physics.base == "drained":
        drained = np.union1d(drained, boundary_facets(m, lambda x: x[1] < tol))
    if physics.drainage == "end-and-unloaded-surface":
        # the fluid's outer surface beyond the load: the skin's, or the tissue's under a
        # skin without pore fluid
        fluid_surface = R_e if skin_fluid != "none" else R_e - skin_m
        drained = np.union1d(drained, _facets_at(m, fluid_surface, B + edge / 2.0, tol))
    core = boundary_facets(m, lambda x: x[0] < R_0 + tol)
    axial_fixed = boundary_facets(m, lambda x: x[1] < tol)
    if physics.core == "bonded":
        axial_fixed = np.union1d(axial_fixed, core)

    def loaded(x: np.ndarray) -> np.ndarray:
        under = np.zeros(x.shape[1], dtype=bool)
        for a, b in bands:
            under |= (x[1] > a) & (x[1] < b)
        return np.asarray((x[0] > R_e - tol) & under)

    return Section(
        mesh=m,
        shear_modulus_pa=mu,
        lame_pa=lam,
        mobility=mobility,
        is_tissue=is_tissue,
        loaded_facets=boundary_facets(m, loaded),
        radial_fixed_facets=core,
        axial_fixed_facets=axial_fixed,
        drained_facets=drained,
        axial_tie_facets=np.zeros(0, dtype=np.int64),
        control_point_m=(R_e, 0.5 * (chambers_m[0][0] + chambers_m[0][1])),
        is_porous=is_porous,
        load_taper_m=(B - edge / 2.0, B + edge / 2.0) if edge > 0 else None,
        chambers_m=tuple(chambers_m),
    )


def _facets_at(mesh: MeshTri, radius_m: float, beyond_z_m: float, tol: float) -> np.ndarray:
    """Facets (boundary or interior) on the cylinder R = ``radius_m`` beyond Z = ``beyond_z_m``."""
    midpoints = mesh.p[:, mesh.facets].mean(axis=1)
    along = np.abs(mesh.p[0, mesh.facets[0]] - mesh.p[0, mesh.facets[1]]) < tol
    return np.flatnonzero(
        along & (np.abs(midpoints[0] - radius_m) < tol) & (midpoints[1] > beyond_z_m)
    )
