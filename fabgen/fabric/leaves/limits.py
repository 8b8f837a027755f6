"""Joint-limit leaves: two per coordinate with position limits.

Maps ``x_lower = q_i - q_min_i`` (``J = e_i``) and ``x_upper = q_max_i - q_i`` (``J = -e_i``), both with
``Jdot = 0``, so the pullback is ``M_q[i, i] += m`` and ``f_q[i] += +-f``. Only coordinates with position
limits (``Robot.limited``) get leaves: continuous joints and a mobile base's unbounded ``x, y, yaw`` have
none (their ``q_min, q_max`` are not limits), so no leaf acts on those coordinates; what bounds the base's
motion is its metric, the obstacle leaves and the planner's output cap.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..algebra import WeightedSpec
from ..context import TreeContext
from .family import X_FLOOR, Contribution, LeafFamily


class JointLimitLeaves(LeafFamily):
    family = "joint_limits"
    suffix = "limit"

    def contribute(self, ctx: TreeContext) -> Contribution:
        n = ctx.robot.dof
        M = ca.SX.zeros(n, n)
        f = ca.SX.zeros(n, 1)
        f_le = ca.SX.zeros(n, 1)
        L = ca.SX(0)
        for i in np.flatnonzero(ctx.robot.limited):
            for sign, x in ((1.0, ctx.q[i] - ctx.robot.q_min[i]), (-1.0, ctx.robot.q_max[i] - ctx.q[i])):
                leaf = self.scalar(ca.fmax(x, X_FLOOR), sign * ctx.qdot[i], ctx.params)
                M[i, i] += leaf.M
                f[i] += sign * leaf.f
                f_le[i] += sign * leaf.f_le
                L += leaf.L
        return Contribution(WeightedSpec(M, f, f_le, L))
