"""Goal attractor: the forcing leaf that turns the tree's geometry into a planner.

On the task variable ``x = fk_ee(q) - x_goal`` (and, with an orientation term, on
``x_o = l (R_ee(q) a - d_goal)``: the tip of the tool axis ``a`` of length ``l`` against its desired
direction ``d_goal``), with ``r = |x|`` (the reference implementation's constants)::

    psi(r) = k (r + (1/a) log(1 + exp(-2 a r)))      smooth |x|, k = 5, a = 10
    grad psi = psi'(r) x / r = k tanh(a r) x / r
    G(r)   = ((m_max - m_min) exp(-(a_m r)^2) + m_min) I,   m_max = 2, m_min = 0.3, a_m = 0.75

The leaf spec is ``(w G, w G grad psi)`` with the sub-goal weight ``w`` (runtime parameters
``w_goal_position`` and ``w_goal_orientation``), pulled into q-space like every other leaf.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..algebra import WeightedSpec

R = sp.Symbol("r", nonnegative=True)
K_PSI, A_PSI = 5.0, 10.0
M_MAX, M_MIN, A_M = 2.0, 0.3, 0.75
POTENTIAL = K_PSI * (R + sp.log(1 + sp.exp(-2 * A_PSI * R)) / A_PSI)
METRIC_SCALE = (M_MAX - M_MIN) * sp.exp(-(A_M * R) ** 2) + M_MIN

_dpsi = sp.lambdify(R, sp.simplify(sp.diff(POTENTIAL, R)), modules=[{"tanh": ca.tanh, "exp": ca.exp}])
_g = sp.lambdify(R, METRIC_SCALE, modules=[{"exp": ca.exp}])
_psi = sp.lambdify(R, POTENTIAL, modules=[{"exp": ca.exp, "log": ca.log}])


@dataclass
class AttractorTerm:
    spec: WeightedSpec
    error_norm: ca.SX
    potential: ca.SX


def attractor(x: ca.SX, J: ca.SX, Jdq: ca.SX, weight: ca.SX) -> AttractorTerm:
    """The weighted attractor leaf on ``x`` (3-D), pulled with ``J``, ``Jdq``."""
    r = ca.norm_2(x)
    grad = _dpsi(r) * x / ca.fmax(r, 1e-12)
    G = weight * _g(r) * ca.SX.eye(x.shape[0])
    leaf = WeightedSpec(G, G @ grad, ca.SX.zeros(x.shape[0], 1), ca.SX(0))
    return AttractorTerm(leaf.pull(J, Jdq), r, weight * _psi(r))
