"""Small symbolic linear algebra for the root solve.

The root metric is symmetric positive definite with a known lower bound on its spectrum: the base inertia
``m_b I`` (``m_b = max(m_base, M_BASE_FLOOR)``) is added to positive semi-definite leaf metrics, so
``M >= m_b I``. ``M x = b`` is solved by an explicit Cholesky factorization ``M = L L^T`` and two triangular
solves, which is smaller and far more accurate than a pseudo-inverse of an SX matrix.

Every exact pivot ``L_jj^2`` of such a matrix is a Schur complement of ``M``, hence ``>= lambda_min(M) >= m_b``.
The pivots are therefore floored at a caller-given ``floor <= m_b``: in exact arithmetic the floor never acts,
in floating point it keeps a pivot that rounding pushed below the bound from dividing by (nearly) zero. The
result is accurate to about ``cond(M) * 1e-16``; the tree keeps ``cond(M)`` below ~1e13 by evaluating its leaves
at a distance floor (see :mod:`fabgen.fabric.leaves.family`), and the exact solution obeys
``|x| <= |b| / m_b``.
"""

from __future__ import annotations

import casadi as ca


def cholesky(M: ca.SX, floor: float) -> ca.SX:
    """Lower-triangular ``L`` with ``L L^T = M`` (only the lower triangle of ``M`` is read); pivots
    ``L_jj^2 >= floor``."""
    n = M.shape[0]
    L = ca.SX.zeros(n, n)
    for j in range(n):
        s = M[j, j] - sum((L[j, k] ** 2 for k in range(j)), ca.SX(0))
        L[j, j] = ca.sqrt(ca.fmax(s, floor))
        for i in range(j + 1, n):
            L[i, j] = (M[i, j] - sum((L[i, k] * L[j, k] for k in range(j)), ca.SX(0))) / L[j, j]
    return L


def cholesky_solve(M: ca.SX, b: ca.SX, floor: float) -> ca.SX:
    """Solve ``M x = b`` for symmetric positive definite ``M >= floor I`` (pivots floored at ``floor``)."""
    n = M.shape[0]
    L = cholesky(M, floor)
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum((L[i, k] * y[k] for k in range(i)), ca.SX(0))) / L[i, i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k, i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i, i]
    return ca.vertcat(*x)
