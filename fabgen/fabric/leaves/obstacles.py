"""Sphere-obstacle leaves: every collision sphere against every obstacle slot.

Map (paper): ``x = |fk_i(q) - x_obst| / (r_obst + r_i) - 1``. One leaf function (see
:mod:`.distance`) is mapped over the obstacle slots with CasADi's serial map and summed in the sphere's
3-D space, so the expression does not grow with the number of slots; each sphere is then pulled into
q-space once with its Jacobian.
"""

from __future__ import annotations

import casadi as ca

from .base import Contribution, LeafFamily
from .distance import sphere_distance_function


class ObstacleLeaves(LeafFamily):
    family = "obstacles"
    suffix = "col"

    def contribute(self, ctx) -> Contribution:
        n_slots = ctx.obstacles.shape[1]
        if n_slots == 0:
            return Contribution(ctx.zero_spec())
        leaf = sphere_distance_function(self)
        out = Contribution(ctx.zero_spec(), functions=[leaf])
        mapped = leaf.map(f"{self.family}_slots", "serial", n_slots, [0, 1, 3, 4], [0, 1, 2, 3, 4])
        for k, sphere in enumerate(ctx.spec.collision_spheres):
            if not sphere.obstacles:
                continue
            pt = ctx.points[k]
            # never_inline: one call node per sphere; the C loops over the slots instead of copying the graph
            M3, f3, fle3, L, c, x = mapped.call([pt.p, pt.pdot, ctx.obstacles[:4, :], sphere.radius, ctx.params],
                                                False, True)
            out.add(ctx.pull_point(pt, M3, f3, fle3, L), c, ca.mmin(x))
        return out
