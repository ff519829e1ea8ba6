"""The poroelastic residual and tangent written as scikit-fem forms: the reference the
vectorised kernel is checked against. They call the same pointwise constitutive functions,
so the check covers the kernel's contractions, weights, masks and scatter."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import BilinearForm, ElementTriP2, ElementVector, FacetBasis, LinearForm, asm
from skfem.helpers import dot

from simulator.spaces import QUADRATURE_ORDER, Spaces


def _grad_h(field, radius):
    H = np.zeros((3, 3, *radius.shape))
    H[:2, :2] = field.grad
    H[2, 2] = field[0] / radius
    return H


def _grad3(field):
    return np.concatenate([field.grad, np.zeros_like(field.grad[:1])])


def _vec3(field):
    return np.concatenate([field, np.zeros_like(field[:1])])


def _mul(A, b):
    """A b for (3, 3, ...) A and (3, ...) b."""
    return np.einsum("ij...,j...->i...", A, b)


def reference_system(spaces: Spaces, formulation, x, x_prev, pressure_pa, dt):
    """(full residual, full tangent) by scikit-fem assembly."""
    ub, pb, sec = spaces.u_basis, spaces.p_basis, spaces.section
    fm = formulation
    u, p = x[: ub.N], x[ub.N :]
    fb = spaces_facet_basis(spaces)
    tissue = np.repeat(sec.is_tissue[:, None], ub.X.shape[1], axis=1).astype(float)
    fields = dict(
        uk=ub.interpolate(u),
        un=ub.interpolate(x_prev[: ub.N]),
        pk=pb.interpolate(p),
        mu=np.repeat(sec.shear_modulus_pa[:, None], ub.X.shape[1], axis=1),
        lam=np.repeat(sec.lame_pa[:, None], ub.X.shape[1], axis=1),
        kappa=np.repeat(sec.mobility[:, None], ub.X.shape[1], axis=1),
        tissue=tissue,
    )

    def state(w):
        k = fm.kinematics(_grad_h(w.uk, w.x[0]))
        return k, w.pk * w.tissue, _grad3(w.pk)

    @LinearForm
    def r_u(v, w):
        k, pk, _ = state(w)
        T = fm.stress(k, w.mu, w.lam) - pk * fm.cofactor(k)
        return np.einsum("ij...,ij...->...", T, _grad_h(v, w.x[0])) * w.x[0]

    @LinearForm
    def r_p(q, w):
        k, _, g = state(w)
        k_n = fm.kinematics(_grad_h(w.un, w.x[0]))
        flux = _mul(fm.mobility(k), g) * w.kappa
        change = fm.volume(k) - fm.volume(k_n)
        return -(change * q + dt * dot(_grad3(q), flux)) * w.x[0] * w.tissue

    @BilinearForm
    def k_uu(du, v, w):
        k, pk, _ = state(w)
        A = fm.stress_tangent(k, w.mu, w.lam) - pk * fm.cofactor_tangent(k)
        return (
            np.einsum("ijkl...,kl...,ij...->...", A, _grad_h(du, w.x[0]), _grad_h(v, w.x[0]))
            * w.x[0]
        )

    @BilinearForm
    def k_up(dp, v, w):
        k, _, _ = state(w)
        G = fm.cofactor(k)
        return -np.einsum("ij...,ij...->...", G, _grad_h(v, w.x[0])) * dp * w.x[0] * w.tissue

    @BilinearForm
    def k_pu(du, q, w):
        k, _, g = state(w)
        dH = _grad_h(du, w.x[0])
        volume = np.einsum("ij...,ij...->...", fm.cofactor(k), dH) * q
        T = fm.mobility_tangent(k, g)
        flux = np.einsum("m...,mil...,il...->...", _grad3(q), T, dH) * w.kappa
        return -(volume + dt * flux) * w.x[0] * w.tissue

    @BilinearForm
    def k_pp(dp, q, w):
        k, _, _ = state(w)
        M = fm.mobility(k)
        return -dt * dot(_grad3(q), _mul(M, _grad3(dp))) * w.kappa * w.x[0] * w.tissue

    @LinearForm
    def r_load(v, w):
        k = fm.kinematics(_grad_h(w.uk, w.x[0]))
        n = np.concatenate([w.n, np.zeros_like(w.n[:1])])
        return pressure_pa * dot(_vec3(v), _mul(fm.cofactor(k), n)) * w.x[0]

    @BilinearForm
    def k_load(du, v, w):
        k = fm.kinematics(_grad_h(w.uk, w.x[0]))
        n = np.concatenate([w.n, np.zeros_like(w.n[:1])])
        dG = np.einsum("ijkl...,kl...->ij...", fm.cofactor_tangent(k), _grad_h(du, w.x[0]))
        return pressure_pa * dot(_vec3(v), _mul(dG, n)) * w.x[0]

    residual = np.concatenate(
        [asm(r_u, ub, **fields) + asm(r_load, fb, uk=fb.interpolate(u)), asm(r_p, pb, **fields)]
    )
    tangent = sp.bmat(
        [
            [
                asm(k_uu, ub, **fields) + asm(k_load, fb, uk=fb.interpolate(u)),
                asm(k_up, pb, ub, **fields),
            ],
            [asm(k_pu, ub, pb, **fields), asm(k_pp, pb, **fields)],
        ]
    ).tocsr()
    return residual, tangent


def spaces_facet_basis(spaces: Spaces) -> FacetBasis:
    return FacetBasis(
        spaces.section.mesh,
        ElementVector(ElementTriP2()),
        facets=spaces.section.loaded_facets,
        intorder=QUADRATURE_ORDER,
    )


def reduction(spaces: Spaces) -> sp.csr_matrix:
    """P with x_full = P y for reduced unknowns y (ties sum, constraints drop)."""
    free = np.flatnonzero(spaces.reduced >= 0)
    return sp.csr_matrix(
        (np.ones(free.size), (free, spaces.reduced[free])), shape=(spaces.n_full, spaces.n_free)
    )
