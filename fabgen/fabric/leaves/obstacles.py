"""Obstacle leaves: every collision sphere against every world slot: moving spheres, planes and boxes.

Maps (paper, and the reference's kinds): spheres ``x = |fk_i(q) - o(t)| / (r_o + r_i) - 1`` in the obstacle's
moving frame (:mod:`.distance`), planes ``x = (n . fk_i(q) - d) / (|n| r_i) - 1`` (:mod:`.plane`), boxes
``x = s_box(fk_i(q)) / r_i - 1`` (:mod:`.box`). All kinds share the family's formulas and parameters (``*_col``).
Each kind's leaf function is mapped over its slots with CasADi's serial map (the expression does not grow with the
number of slots), the results are summed in the sphere's 3-D space, and each sphere is pulled into q-space once
with its Jacobian.
"""

from __future__ import annotations

import casadi as ca

from ..context import TreeContext
from .base import Contribution, LeafFamily
from .box import box_distance_function
from .distance import sphere_distance_function
from .plane import plane_distance_function

#: the world kinds: (field of context.World, leaf function factory)
KINDS = (("obstacles", sphere_distance_function), ("planes", plane_distance_function),
         ("boxes", box_distance_function))


class ObstacleLeaves(LeafFamily):
    family = "obstacles"
    suffix = "col"

    def contribute(self, ctx: TreeContext) -> Contribution:
        out = Contribution(ctx.zero_spec())
        mapped = []
        for kind, factory in KINDS:
            slots = getattr(ctx.world, kind)
            if slots.shape[1] == 0:
                continue
            leaf = factory(self)
            out.functions.append(leaf)
            n = slots.shape[1]
            mapped.append((slots, leaf.map(f"{self.family}_{kind}_slots", "serial", n, [0, 1, 3, 4],
                                           [0, 1, 2, 3, 4, 6])))
        if not mapped:
            return out
        for k, sphere in enumerate(ctx.spec.collision_spheres):
            if not sphere.obstacles:
                continue
            pt = ctx.points[k]
            M3, f3, fle3, L, contact, energy, dist = (ca.SX(0),) * 6 + ([],)
            for slots, fn in mapped:
                # never_inline: one call node per sphere and kind; the C loops over the slots
                m, f, fl, l, c, x, e = fn.call([pt.p, pt.pdot, slots, sphere.radius, ctx.params], False, True)
                M3, f3, fle3, L, contact, energy = M3 + m, f3 + f, fle3 + fl, L + l, contact + c, energy + e
                dist.append(ca.mmin(x))
            out.add(ctx.pull_point(pt, M3, f3, fle3, L), contact, ca.mmin(ca.vertcat(*dist)), energy)
        return out
