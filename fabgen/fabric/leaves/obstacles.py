"""Obstacle leaves: every collision sphere against every world slot of every world kind (:mod:`fabgen.world`).

Each kind owns its map (spheres ``x = |fk_i(q) - o(t)| / (r_o + r_i) - 1`` in the obstacle's moving frame, planes
``x = (n . fk_i(q) - d) / (|n| r_i) - 1``, boxes ``x = s_box(fk_i(q)) / r_i - 1``, capsules as spheres about the
nearest point of their axis); all kinds share the family's formulas and parameters (``*_col``): a collision is a
collision, and one parameter set keeps the search space the paper's.

Each leaf lives in the 3-D space of its collision sphere's centre, so the family works in two steps:

* **sums** (:meth:`ObstacleLeaves.sphere_sums`): per collision sphere, its leaves over all slots of every kind,
  reduced in the sphere's space to one column of :data:`SUM_FIELDS` (the metrics, forcings, energies and energy
  terms added, the contact flags counted, the smallest distance kept). In the tree's CasADi Function each kind's
  leaf function is mapped over its slots with CasADi's serial map (the expression does not grow with the slots);
  the generated C library computes the same sums with a loop over the slots *in use* (``n_obstacles``, ...),
  adding kind by kind in the same order, so its cost follows the used slots and its code and stack do not grow
  with the compiled ones;
* **pull** (:meth:`ObstacleLeaves.contribute`): each sphere's column is pulled into q-space once, with its
  Jacobian (computed once for all its leaves).
"""

from __future__ import annotations

import casadi as ca

from ..context import TaskPoint, TreeContext, World
from .base import Contribution, LeafFamily
from .distance import LEAF_OUTPUTS, NO_DISTANCE, kind_leaf_function

#: one collision sphere's leaves reduced over all world slots, the obstacle input of the tree's root stage:
#: (leaf output, size, reduction) in :data:`~.distance.LEAF_OUTPUTS` order; ``sum`` adds (an inactive slot adds
#: exact zeros), ``min`` keeps the smallest value (:data:`~.distance.NO_DISTANCE` when no slot is in use)
SUM_FIELDS: tuple[tuple[str, int, str], ...] = (("M3", 9, "sum"), ("f3", 3, "sum"), ("f_le3", 3, "sum"),
                                                ("L", 1, "sum"), ("contact", 1, "sum"), ("x", 1, "min"),
                                                ("E", 2, "sum"))
SUM_SIZE = sum(size for _, size, _ in SUM_FIELDS)
assert tuple(name for name, _, _ in SUM_FIELDS) == tuple(LEAF_OUTPUTS)


def sum_offsets() -> dict[str, int]:
    """Offset of each :data:`SUM_FIELDS` entry in a sphere's column."""
    out, k = {}, 0
    for name, size, _ in SUM_FIELDS:
        out[name] = k
        k += size
    return out


def _dense(fn: ca.Function) -> ca.Function:
    """``fn`` with dense outputs (the C wrapper reduces every entry of a leaf's result; a plane leaf's
    curvature terms, for one, are structural zeros)."""
    args = fn.sx_in()
    return ca.Function(fn.name(), args, [ca.densify(o) for o in fn.call(args)], fn.name_in(), fn.name_out(),
                       {"cse": True})


class ObstacleLeaves(LeafFamily):
    family = "obstacles"
    suffix = "col"

    def slot_functions(self, world: World) -> list[tuple[str, ca.Function, ca.Function | None]]:
        """``(port, leaf, gate)`` of every world kind with at least one slot, in layout order: the leaf
        ``(p, pdot, slot, r, params) -> LEAF_OUTPUTS`` for one sphere and one slot, and its gate
        ``(p, pdot, slot, r) -> (approach, contact, x)`` where the family's energy vanishes on receding leaves
        (:attr:`~.base.LeafFamily.vanishes_receding`; else None): the C library evaluates the leaf only where
        the gate's ``approach`` is 1, the other leaves' outputs being exact zeros."""
        return [(kind.port, _dense(kind_leaf_function(self, kind)),
                 kind_leaf_function(self, kind, gate=True) if self.vanishes_receding else None)
                for kind, slots in world.kinds if slots.shape[1] > 0]

    def sphere_sums(self, points: list[TaskPoint], ctx: TreeContext,
                    leaves: list[tuple[str, ca.Function, ca.Function | None]]) -> ca.SX:
        """``SUM_SIZE x n`` (one column per collision sphere that checks obstacles, in spec order): the sums of
        the module docstring over every slot, each kind's leaf of ``leaves`` (:meth:`slot_functions` of
        ``ctx.world``) mapped serially over its slots."""
        mapped = [(ctx.world.slots(port), leaf.map(f"{self.family}_{port}_slots", "serial",
                                                   ctx.world.slots(port).shape[1], [0, 1, 3, 4], [0, 1, 2, 3, 4, 6]))
                  for port, leaf, _ in leaves]
        columns = []
        for k, sphere in enumerate(ctx.spec.collision_spheres):
            if not sphere.obstacles or not mapped:
                continue
            pt = points[k]
            acc = [ca.SX(0)] * len(SUM_FIELDS)
            x_min = ca.SX(NO_DISTANCE)
            for slots, fn in mapped:
                # never_inline: one call node per sphere and kind; the C loops over the slots
                outs = fn.call([pt.p, pt.pdot, slots, sphere.radius, ctx.params], False, True)
                x_min = ca.fmin(x_min, ca.mmin(outs[5]))   # x is per slot (not reduced by the map)
                acc = [a + o if i != 5 else a for i, (a, o) in enumerate(zip(acc, outs))]
            acc[5] = x_min
            columns.append(ca.vertcat(*(ca.reshape(a, -1, 1) for a in acc)))
        return ca.horzcat(*columns) if columns else ca.SX(SUM_SIZE, 0)

    def contribute(self, ctx: TreeContext) -> Contribution:
        """Pull each sphere's column of ``ctx.obstacle_sums`` into q-space."""
        out = Contribution(ctx.zero_spec())
        sums = ctx.obstacle_sums
        if sums is None or sums.shape[1] == 0:
            return out
        at = sum_offsets()
        spheres = [k for k, s in enumerate(ctx.spec.collision_spheres) if s.obstacles]
        for col, k in enumerate(spheres):
            s = sums[:, col]
            M3 = ca.reshape(s[at["M3"]:at["M3"] + 9], 3, 3)
            out.add(ctx.pull_point(ctx.points[k], M3, s[at["f3"]:at["f3"] + 3], s[at["f_le3"]:at["f_le3"] + 3],
                                   s[at["L"]]), s[at["contact"]], s[at["x"]], s[at["E"]:at["E"] + 2])
        return out
