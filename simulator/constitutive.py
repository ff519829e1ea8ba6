"""Pointwise constitutive and kinematic quantities of the two formulations.

Every array carries its tensor indices first and the quadrature layout
(elements, points) last, as scikit-fem's fields do. ``H`` is the 3 × 3
axisymmetric displacement gradient in (R, Z, Θ): its R–Z block is the
in-plane gradient and H_ΘΘ = u_R / R.

Both formulations present the same interface, so that assembly, Newton and
time stepping do not know which one they drive. ``kinematics(H)`` computes
what the other functions share (F, F⁻¹, J) once per evaluation; then

* ``stress(k, mu, lam)``: effective first Piola–Kirchhoff stress and
  ``stress_tangent``: its derivative ∂P'/∂F;
* ``volume(k)``: J − 1 and ``cofactor(k)``: ∂J/∂F = J F⁻ᵀ (the Biot
  coupling: total stress P' − p J F⁻ᵀ, and the pressure-load area map
  da n = J F⁻ᵀ N dA) with ``cofactor_tangent``;
* ``mobility(k)``: the pulled-back Darcy tensor J C⁻¹ (to be scaled by k/η)
  and ``mobility_tangent(k, g)``: ∂(q · J C⁻¹ g)/∂F as a linear map of q (the
  ``…5`` variants: only the axisymmetric components of the pair ∂F).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem.helpers import det, inv


def _identity_like(H: np.ndarray) -> np.ndarray:
    return np.broadcast_to(np.eye(3).reshape(3, 3, *([1] * (H.ndim - 2))), H.shape)


def _delta4(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """δ_ik δ_JL and δ_iL δ_Jk as (3, 3, 3, 3) arrays broadcastable against H's layout."""
    eye = np.eye(3)
    tail = [1] * (H.ndim - 2)
    ikjl = np.einsum("ik,jl->ijkl", eye, eye).reshape(3, 3, 3, 3, *tail)
    iljk = np.einsum("il,jk->ijkl", eye, eye).reshape(3, 3, 3, 3, *tail)
    return ikjl, iljk


def _times_vector(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A_im v_m, written out: einsum's generic loop is several times slower on these arrays."""
    return np.asarray(A[:, 0] * v[0] + A[:, 1] * v[1] + A[:, 2] * v[2])


def _c_inverse(k: Kinematics) -> np.ndarray:
    """C⁻¹_ij = F⁻¹_im F⁻¹_jm, written out as in ``_times_vector``."""
    f = k.F_inv
    return np.asarray(sum((f[:, None, m] * f[None, :, m] for m in range(3)), np.zeros(f.shape)))


@dataclass(frozen=True)
class Kinematics:
    """H and, for finite strain, F = I + H, F⁻¹, F⁻ᵀ and J at the quadrature points."""

    H: np.ndarray
    finite: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # F, F⁻¹, J

    def _finite(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.finite is None:
            raise TypeError("the small-strain kinematics have no deformation gradient")
        return self.finite

    @property
    def F(self) -> np.ndarray:  # noqa: N802 - the method's notation
        return self._finite()[0]

    @property
    def F_inv(self) -> np.ndarray:  # noqa: N802
        return self._finite()[1]

    @property
    def J(self) -> np.ndarray:  # noqa: N802
        return self._finite()[2]

    @property
    def f_it(self) -> np.ndarray:
        return np.swapaxes(self.F_inv, 0, 1)


# The axisymmetric index pairs (R, Z, Θ) of simulator.spaces.COMPONENTS, as a pair a = (i, J)
# down the rows and b = (k, L) across the columns of a 5 × 5 block.
_PAIR_ROWS = np.array([0, 0, 1, 1, 2])
_PAIR_COLS = np.array([0, 1, 0, 1, 2])
_I, _J = _PAIR_ROWS[:, None], _PAIR_COLS[:, None]
_K, _L = _PAIR_ROWS[None, :], _PAIR_COLS[None, :]
_IKJL5 = ((_I == _K) & (_J == _L)).astype(float)[:, :, None, None]
_ILJK5 = ((_I == _L) & (_J == _K)).astype(float)[:, :, None, None]
_IJKL5 = ((_I == _J) & (_K == _L)).astype(float)[:, :, None, None]


def _outer5(A: np.ndarray) -> np.ndarray:
    """A_iJ A_kL on the axisymmetric pairs only: (5, 5, ...)."""
    return np.asarray(A[_I, _J] * A[_K, _L])


def _crossed5(A: np.ndarray) -> np.ndarray:
    """A_kJ A_iL on the axisymmetric pairs only: (5, 5, ...)."""
    return np.asarray(A[_K, _J] * A[_I, _L])


def _outer(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A_iJ B_kL."""
    return np.asarray(np.einsum("ij...,kl...->ijkl...", A, B))


def _crossed(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A_kJ B_iL."""
    return np.asarray(np.einsum("kj...,il...->ijkl...", A, B))


class FiniteStrain:
    """Total-Lagrangian finite-deformation poroelasticity (METHOD.md section 6).

    Compressible neo-Hookean skeleton Ψ = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)²,
    incompressible constituents (Biot coefficient 1), Darcy flow pulled back to
    the reference configuration, and the chamber pressure as a follower load.
    """

    name = "finite"

    @staticmethod
    def kinematics(H: np.ndarray) -> Kinematics:
        F = H + _identity_like(H)
        return Kinematics(H=H, finite=(F, np.asarray(inv(F)), np.asarray(det(F))))

    @staticmethod
    def axisymmetric_kinematics(H: np.ndarray) -> Kinematics:
        """``kinematics`` of an axisymmetric H (only the R–Z block and H_ΘΘ non-zero): F is
        block-diagonal, so F⁻¹ and J come from the 2 × 2 block and F_ΘΘ in closed form."""
        F = H + _identity_like(H)
        a, b, c, d, f = F[0, 0], F[0, 1], F[1, 0], F[1, 1], F[2, 2]
        det2 = a * d - b * c
        F_inv = np.zeros_like(F)
        F_inv[0, 0], F_inv[0, 1] = d / det2, -b / det2
        F_inv[1, 0], F_inv[1, 1] = -c / det2, a / det2
        F_inv[2, 2] = 1.0 / f
        return Kinematics(H=H, finite=(F, F_inv, det2 * f))

    @staticmethod
    def stress(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """P' = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ."""
        return np.asarray(mu * (k.F - k.f_it) + lam * np.log(k.J) * k.f_it)

    @staticmethod
    def stress_tangent(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """∂P'_iJ/∂F_kL = μ δ_ik δ_JL + λ F⁻ᵀ_iJ F⁻ᵀ_kL + (μ − λ ln J) F⁻ᵀ_kJ F⁻ᵀ_iL."""
        ikjl, _ = _delta4(k.H)
        F_it = k.f_it
        return np.asarray(
            mu * ikjl + lam * _outer(F_it, F_it) + (mu - lam * np.log(k.J)) * _crossed(F_it, F_it)
        )

    @staticmethod
    def stress_tangent5(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``stress_tangent`` on the axisymmetric pairs only, (5, 5, E, Q): the assembly needs
        no other component, and 25 of the 81 cost a third of the time."""
        F_it = k.f_it
        return np.asarray(
            mu * _IKJL5 + lam * _outer5(F_it) + (mu - lam * np.log(k.J)) * _crossed5(F_it)
        )

    @staticmethod
    def cofactor_tangent5(k: Kinematics) -> np.ndarray:
        """``cofactor_tangent`` on the axisymmetric pairs only, (5, 5, E, Q)."""
        F_it = k.f_it
        return np.asarray(k.J * (_outer5(F_it) - _crossed5(F_it)))

    @staticmethod
    def total_stress_tangent5(
        k: Kinematics, mu: np.ndarray, lam: np.ndarray, p: np.ndarray
    ) -> np.ndarray:
        """∂(P' − p J F⁻ᵀ)/∂F on the axisymmetric pairs, ``stress_tangent5`` − p
        ``cofactor_tangent5`` with the two products of F⁻ᵀ they share formed once:
        μ δ_ik δ_JL + (λ − p J) F⁻ᵀ_iJ F⁻ᵀ_kL + (μ − λ ln J + p J) F⁻ᵀ_kJ F⁻ᵀ_iL."""
        F_it, pJ = k.f_it, p * k.J
        return np.asarray(
            mu * _IKJL5
            + (lam - pJ) * _outer5(F_it)
            + (mu - lam * np.log(k.J) + pJ) * _crossed5(F_it)
        )

    @staticmethod
    def volume(k: Kinematics) -> np.ndarray:
        """J − 1."""
        return np.asarray(k.J - 1.0)

    @staticmethod
    def cofactor(k: Kinematics) -> np.ndarray:
        """J F⁻ᵀ."""
        return np.asarray(k.J * k.f_it)

    @staticmethod
    def cofactor_tangent(k: Kinematics) -> np.ndarray:
        """∂(J F⁻ᵀ)_iJ/∂F_kL = J (F⁻ᵀ_iJ F⁻ᵀ_kL − F⁻ᵀ_kJ F⁻ᵀ_iL)."""
        F_it = k.f_it
        return np.asarray(k.J * (_outer(F_it, F_it) - _crossed(F_it, F_it)))

    @staticmethod
    def mobility(k: Kinematics) -> np.ndarray:
        """J C⁻¹ = J F⁻¹ F⁻ᵀ."""
        return np.asarray(k.J * _c_inverse(k))

    @staticmethod
    def mobility_tangent(k: Kinematics, g: np.ndarray) -> np.ndarray:
        """T_m,iL with ∂(q · J C⁻¹ g)/∂F_iL = q_m T_m,iL.

        T_m,iL = J [F⁻ᵀ_iL (C⁻¹g)_m − F⁻ᵀ_im (C⁻¹g)_L − (F⁻ᵀg)_i C⁻¹_Lm].
        """
        F_it = k.f_it
        c_inv = _c_inverse(k)
        c_inv_g = np.einsum("ij...,j...->i...", c_inv, g)
        f_it_g = np.einsum("ij...,j...->i...", F_it, g)
        return np.asarray(
            k.J
            * (
                np.einsum("il...,m...->mil...", F_it, c_inv_g)
                - np.einsum("im...,l...->mil...", F_it, c_inv_g)
                - np.einsum("i...,lm...->mil...", f_it_g, c_inv)
            )
        )

    @staticmethod
    def mobility_tangent5(k: Kinematics, g: np.ndarray) -> np.ndarray:
        """``mobility_tangent`` on the axisymmetric pairs (i, L) only, (3, 5, E, Q)."""
        F_it = k.f_it
        c_inv = _c_inverse(k)  # symmetric: C⁻¹_Lm = C⁻¹_mL
        c_inv_g, f_it_g = _times_vector(c_inv, g), _times_vector(F_it, g)
        return np.asarray(
            k.J
            * (
                F_it[_PAIR_ROWS, _PAIR_COLS][None] * c_inv_g[:, None]
                - np.swapaxes(F_it[_PAIR_ROWS], 0, 1) * c_inv_g[_PAIR_COLS][None]
                - f_it_g[_PAIR_ROWS][None] * c_inv[:, _PAIR_COLS]
            )
        )


class SmallStrain:
    """Small-strain Biot poroelasticity with a dead pressure load (METHOD.md section 6)."""

    name = "linear"

    @staticmethod
    def kinematics(H: np.ndarray) -> Kinematics:
        return Kinematics(H=H)

    axisymmetric_kinematics = kinematics

    @staticmethod
    def stress(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """σ' = λ tr ε I + 2 μ ε, ε = sym H."""
        eps = 0.5 * (k.H + np.swapaxes(k.H, 0, 1))
        return np.asarray(lam * np.trace(k.H) * _identity_like(k.H) + 2.0 * mu * eps)

    @staticmethod
    def stress_tangent(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """λ δ_iJ δ_kL + μ (δ_ik δ_JL + δ_iL δ_Jk)."""
        ikjl, iljk = _delta4(k.H)
        ijkl = np.einsum("ij,kl->ijkl", np.eye(3), np.eye(3)).reshape(ikjl.shape)
        return np.asarray(lam * ijkl + mu * (ikjl + iljk))

    @staticmethod
    def stress_tangent5(k: Kinematics, mu: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``stress_tangent`` on the axisymmetric pairs only, (5, 5, E, 1)."""
        return np.asarray(lam * _IJKL5 + mu * (_IKJL5 + _ILJK5))

    @staticmethod
    def cofactor_tangent5(k: Kinematics) -> np.ndarray:
        return np.zeros((5, 5, *k.H.shape[2:]))

    @staticmethod
    def total_stress_tangent5(
        k: Kinematics, mu: np.ndarray, lam: np.ndarray, p: np.ndarray
    ) -> np.ndarray:
        """``stress_tangent5``: the pore pressure adds nothing to the small-strain tangent."""
        return np.broadcast_to(SmallStrain.stress_tangent5(k, mu, lam), (5, 5, *p.shape))

    @staticmethod
    def volume(k: Kinematics) -> np.ndarray:
        """tr ε."""
        return np.asarray(np.trace(k.H))

    @staticmethod
    def cofactor(k: Kinematics) -> np.ndarray:
        return np.array(_identity_like(k.H))

    @staticmethod
    def cofactor_tangent(k: Kinematics) -> np.ndarray:
        return np.zeros((3, 3, *k.H.shape))

    @staticmethod
    def mobility(k: Kinematics) -> np.ndarray:
        return np.array(_identity_like(k.H))

    @staticmethod
    def mobility_tangent(k: Kinematics, g: np.ndarray) -> np.ndarray:
        return np.zeros((3, *k.H.shape))

    @staticmethod
    def mobility_tangent5(k: Kinematics, g: np.ndarray) -> np.ndarray:
        return np.zeros((3, 5, *k.H.shape[2:]))


Formulation = type[FiniteStrain] | type[SmallStrain]
FORMULATIONS: dict[str, Formulation] = {"finite": FiniteStrain, "linear": SmallStrain}
