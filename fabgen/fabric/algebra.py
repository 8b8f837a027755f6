"""Spec algebra of optimization fabrics: weighted specs, pullback, summation, energization.

A leaf contributes a *weighted geometry*: its metric ``M`` comes from the leaf's Finsler energy ``L``, its
forcing is ``f = M h`` with ``h`` the leaf geometry (``xddot + h = 0``). Alongside it we carry the
Euler-Lagrange forcing ``f_le`` of ``L`` and the energy value ``L`` itself, so that the summed
Lagrangian of the tree is available at the root (for the energization coefficient ``alpha_le``).

Pullback along a map ``x = phi(q)`` with ``J = dphi/dq`` and ``Jdq = Jdot qdot``::

    M_q = J^T M J,   f_q = J^T (f + M Jdq),   f_le_q = J^T (f_le + M Jdq),   L_q = L

Summation adds every field. The energization coefficient of a weighted geometry ``(M_e h, ...)`` with
energy ``L_e -> (M_e, f_e)`` is (reference sign convention, ``qddot = -h - alpha qdot``)::

    alpha = -(qdot^T M_e qdot + eps)^-1  qdot^T (M_e h - f_e)

which makes ``qddot = -h - alpha qdot`` keep ``L_e`` constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

#: regularization of the energization denominator (qdot = 0 gives alpha = 0)
ALPHA_EPS = 1e-6


@dataclass
class WeightedSpec:
    """A weighted geometry with its Lagrangian, in some space: ``M xddot + f = 0``."""

    M: ca.SX
    f: ca.SX
    f_le: ca.SX
    L: ca.SX

    @staticmethod
    def zeros(n: int) -> "WeightedSpec":
        return WeightedSpec(ca.SX.zeros(n, n), ca.SX.zeros(n, 1), ca.SX.zeros(n, 1), ca.SX.zeros(1, 1))

    def __add__(self, other: "WeightedSpec") -> "WeightedSpec":
        return WeightedSpec(self.M + other.M, self.f + other.f, self.f_le + other.f_le, self.L + other.L)

    def pull(self, J: ca.SX, Jdq: ca.SX) -> "WeightedSpec":
        """Pullback along a map with Jacobian ``J`` and curvature term ``Jdq = Jdot qdot``."""
        MJdq = self.M @ Jdq
        return WeightedSpec(J.T @ self.M @ J, J.T @ (self.f + MJdq), J.T @ (self.f_le + MJdq), self.L)


def energization_alpha(qdot: ca.SX, M_e: ca.SX, f_e: ca.SX, M_e_h: ca.SX) -> ca.SX:
    """Energization coefficient: ``alpha = -(qdot^T M_e qdot + eps)^-1 qdot^T (M_e h - f_e)``."""
    return -ca.dot(qdot, M_e_h - f_e) / (ca.dot(qdot, M_e @ qdot) + ALPHA_EPS)
