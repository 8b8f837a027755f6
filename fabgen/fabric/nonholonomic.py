"""The fabric solved in the actuated velocities of a base with a velocity map ``qdot = J(q) u``
(:meth:`fabgen.bases.BaseType.velocity_map`; a differential drive's ``J_nh``, :mod:`fabgen.bases.diff_drive`).

Solve in ``u``. A fabric in ``q`` is ``M qddot + f = 0`` (``n`` equations); with ``qddot = J udot + Jdot u``
it has as many unknowns as ``u`` has entries (``n - 1`` for a differential drive, whose ``J_nh`` the rest of
this docstring writes). Its pull along ``qdot = J_nh u`` (the pullback of the spec ``(M, f)`` with
``Jdot qdot -> Jdot_nh u``) is the square system::

    (J_nh^T M J_nh) udot = -J_nh^T (f + M Jdot_nh u)

whose solution is the least-squares solution of the ``q``-space fabric in ``M``'s norm:
``udot = argmin |J_nh udot + Jdot_nh u + M^-1 f|_M`` (the residual is ``M``-orthogonal to the range of
``J_nh``); a ``qddot`` that the base can follow (``qddot = J_nh a + Jdot_nh u`` for some ``a``) is reproduced
exactly. ``J_nh^T M J_nh`` is symmetric positive definite with ``lambda_min >= lambda_min(M)`` (from
``J_nh^T J_nh >= I``: ``x^T J^T M J x >= lambda_min(M) |J x|^2 >= lambda_min(M) |x|^2``), so the root's
Cholesky solve (:func:`fabgen.fabric.linalg.cholesky_solve`, pivots floored at the base inertia's bound) applies
unchanged. The reference solves the same system with ``(M J_nh)^+`` through the damped normal equations
``((M J)^T M J + 1e-6 I)^-1 (M J)^T``: the least squares of ``M qddot + f`` in the Euclidean norm (weight
``M^2`` instead of ``M``) and an explicit inverse; both agree whenever the fabric's ``qddot`` is reachable.

Damping passes through: since ``(J^T M J)^-1 J^T M J u = u``, the speed-controlled forced fabric
``M qddot + f_f + (a_ex + beta) M qdot = 0`` with ``qdot = J_nh u`` gives::

    udot = solve_in_u(M, f_f, J_nh, Jdot_nh u) - (a_ex + beta) u

the reference's ``- beta u`` of its ``u``-space damping. With the base at rest (``v = omega = 0``) ``Jdot_nh u = 0``
and the arm's rows of ``J_nh`` are the identity.
"""

from __future__ import annotations

import casadi as ca

from .algebra import WeightedSpec
from .linalg import cholesky_solve


def solve_in_u(M: ca.SX, f: ca.SX, J: ca.SX, jdot_u: ca.SX, floor: float) -> ca.SX:
    """``udot`` of the fabric ``M qddot + f = 0`` under ``qdot = J u``: the solution of
    ``(J^T M J) udot = -J^T (f + M Jdot u)`` (the pull of :class:`~fabgen.fabric.algebra.WeightedSpec` along
    ``qdot = J u``), the least-squares solution in ``M``'s norm (module docstring), by
    a Cholesky factorization of ``J^T M J`` with pivots floored at ``floor`` (``<= lambda_min(M)``: valid for
    ``J_nh``, whose ``J^T J >= I``).

    Args:
        M: (n, n) symmetric positive definite metric of the fabric in ``q``.
        f: (n, 1) its force (``M qddot + f = 0``).
        J: (n, n - 1) ``J_nh``.
        jdot_u: (n, 1) ``Jdot_nh u``.
        floor: lower bound of ``lambda_min(M)`` (the root's ``M_BASE_FLOOR``).
    """
    pulled = WeightedSpec(ca.SX(M), ca.SX(f), ca.SX(f), ca.SX(0)).pull(ca.SX(J), ca.SX(jdot_u))
    return cholesky_solve(pulled.M, -pulled.f, floor)
