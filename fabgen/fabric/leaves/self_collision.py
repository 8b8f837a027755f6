"""Self-collision leaves: every sphere of a pair's first link against every sphere of its second.

Map (paper): ``x = |fk_i(q) - fk_j(q)| / (r_i + r_j) - 1``. This is the sphere-distance leaf of
:mod:`.distance` in the space of the relative position ``d = p_i - p_j`` (an "obstacle" of radius
``r_j`` at the origin), pulled into q-space with ``J_d = J_i - J_j`` and ``Jdq_d = Jdq_i - Jdq_j``.
"""

from __future__ import annotations

import casadi as ca

from ..context import TreeContext
from .family import Contribution, LeafFamily
from .distance import sphere_distance_function


class SelfCollisionLeaves(LeafFamily):
    family = "self_collision"
    suffix = "self"

    def contribute(self, ctx: TreeContext) -> Contribution:
        leaf = sphere_distance_function(self, moving=False)
        out = Contribution(ctx.zero_spec(), functions=[leaf])
        for i, j in ctx.spec.sphere_pairs():
            rel = ctx.points[i] - ctx.points[j]
            other = ca.vertcat(0, 0, 0, ctx.spec.collision_spheres[j].radius)
            M3, f3, fle3, L, c, x, e = leaf.call([rel.p, rel.pdot, other, ctx.spec.collision_spheres[i].radius,
                                                  ctx.params], False, True)
            out.add(ctx.pull_point(rel, M3, f3, fle3, L), c, x, e)
        return out
