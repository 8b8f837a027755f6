"""Goal attractor: the forcing leaf that turns the tree's geometry into a planner.

On the task variable ``x = fk_ee(q) - x_goal`` (and, with an orientation term, on
``x_o = l (R_ee(q) a - d_goal)``: the tip of the tool axis ``a`` of length ``l`` against its desired
direction ``d_goal``), with ``r = |x|`` (the reference implementation's constants)::

    psi(r) = k (r + (1/a) log(1 + exp(-2 a r)))      smooth |x|, k = 5, a = 10
    grad psi = psi'(r) x / r = k tanh(a r) x / r
    G(r)   = ((m_max - m_min) exp(-(a_m r)^2) + m_min) I,   m_max = 2, m_min = 0.3, a_m = 0.75

The leaf follows the reference implementation's convention: its Lagrangian is ``L = xdot^T G xdot``,
so its metric is ``M = d^2 L / d xdot^2 = 2 G``, and the sub-goal weight ``w`` (runtime parameters
``w_goal_position`` and ``w_goal_orientation``) scales the potential only::

    M    = 2 G
    f    = M grad(w psi) = 2 w G grad psi
    f_le = (d^2 L / dx dxdot) xdot - dL/dx = 2 (grad g . xdot) xdot - |xdot|^2 grad g,   G = g I
    L    = xdot^T G xdot

so ``w = 0`` removes the forcing while the metric stays, and a weight means the same in both
implementations. The leaf is pulled into q-space like every other leaf. Its Lagrangian joins the
forced tree only: the speed control's ``alpha_le`` is computed on the root (unforced) tree, as in the
reference implementation.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..algebra import WeightedSpec
from ..formulas import euler_lagrange

R = sp.Symbol("r", nonnegative=True)
R2 = sp.Symbol("r2", nonnegative=True)   # r^2, so that G is smooth at x = 0 (no derivative of |x| there)
K_PSI, A_PSI = 5.0, 10.0
M_MAX, M_MIN, A_M = 2.0, 0.3, 0.75
POTENTIAL = K_PSI * (R + sp.log(1 + sp.exp(-2 * A_PSI * R)) / A_PSI)
METRIC_SCALE = (M_MAX - M_MIN) * sp.exp(-(A_M * R) ** 2) + M_MIN

_dpsi = sp.lambdify(R, sp.simplify(sp.diff(POTENTIAL, R)), modules=[{"tanh": ca.tanh, "exp": ca.exp}])
_g_of_r2 = sp.lambdify(R2, sp.simplify(METRIC_SCALE.subs(R, sp.sqrt(R2))), modules=[{"exp": ca.exp}])
_psi = sp.lambdify(R, POTENTIAL, modules=[{"exp": ca.exp, "log": ca.log}])


@dataclass
class AttractorTerm:
    """A pulled attractor leaf with its diagnostics."""

    #: the leaf spec in q-space
    spec: WeightedSpec
    #: ``|x|``, the sub-goal's error
    error_norm: ca.SX
    #: the weighted potential ``w psi(|x|)``
    potential: ca.SX


def attractor_leaf(x: ca.SX, xdot: ca.SX, weight: ca.SX) -> WeightedSpec:
    """The attractor leaf ``(2 G, 2 w G grad psi, f_le, xdot^T G xdot)`` in the task space of ``x``."""
    r = ca.norm_2(x)
    grad = _dpsi(r) * x / ca.fmax(r, 1e-12)
    xs, vs = ca.SX.sym("x", x.shape[0]), ca.SX.sym("xdot", x.shape[0])
    L = _g_of_r2(ca.dot(xs, xs)) * ca.dot(vs, vs)
    M, f_le = euler_lagrange(L, xs, vs)
    # densified: a goal link whose position has a structurally zero component (a planar robot) is fine too
    M, f_le, L = ca.substitute([M, f_le, L], [xs, vs], [ca.densify(x), ca.densify(xdot)])
    return WeightedSpec(M, M @ (weight * grad), f_le, L)


def attractor(x: ca.SX, xdot: ca.SX, J: ca.SX, Jdq: ca.SX, weight: ca.SX) -> AttractorTerm:
    """The weighted attractor leaf on ``x`` (velocity ``xdot``), pulled with ``J`` and ``Jdq = Jdot qdot``."""
    leaf = attractor_leaf(x, xdot, weight)
    r = ca.norm_2(x)
    return AttractorTerm(leaf.pull(J, Jdq), r, weight * _psi(r))
