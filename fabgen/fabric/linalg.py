"""Small symbolic linear algebra for the root solve.

The root metric is symmetric positive definite (the base inertia ``m_base I`` is added to every tree),
so ``M x = b`` is solved by an explicit Cholesky factorization ``M = L L^T`` and two triangular solves.
This is smaller and far more accurate than a pseudo-inverse of an SX matrix. Pivots are floored at
``PIVOT_FLOOR`` so a numerically indefinite matrix gives a large but finite result, never NaN.
"""

from __future__ import annotations

import casadi as ca

PIVOT_FLOOR = 1e-12


def cholesky(M: ca.SX) -> ca.SX:
    """Lower-triangular ``L`` with ``L L^T = M`` (only the lower triangle of ``M`` is read)."""
    n = M.shape[0]
    L = ca.SX.zeros(n, n)
    for j in range(n):
        s = M[j, j] - sum((L[j, k] ** 2 for k in range(j)), ca.SX(0))
        L[j, j] = ca.sqrt(ca.fmax(s, PIVOT_FLOOR))
        for i in range(j + 1, n):
            L[i, j] = (M[i, j] - sum((L[i, k] * L[j, k] for k in range(j)), ca.SX(0))) / L[j, j]
    return L


def cholesky_solve(M: ca.SX, b: ca.SX) -> ca.SX:
    """Solve ``M x = b`` for symmetric positive definite ``M``."""
    n = M.shape[0]
    L = cholesky(M)
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum((L[i, k] * y[k] for k in range(i)), ca.SX(0))) / L[i, i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k, i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i, i]
    return ca.vertcat(*x)
