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

A collision capsule's leaves live in the 6-D space of its two ends (:func:`~.distance.capsule_leaf_function`):
its sums are columns of :data:`CAPSULE_SUM_FIELDS` (:meth:`ObstacleLeaves.capsule_sums`), pulled with the
stacked Jacobians of the ends.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from ..algebra import WeightedSpec
from ..braking import BRAKE_FIELDS, braking_budgets
from ...world import by_port
from ..context import TaskPoint, TreeContext, World
from .family import Contribution, LeafFamily
from .distance import CAPSULE_LEAF_OUTPUTS, LEAF_OUTPUTS, NO_DISTANCE, capsule_leaf_function, kind_leaf_function

if TYPE_CHECKING:
    from ...spec import LeafFormulas, PlannerSpec

#: one collision sphere's leaves reduced over all world slots, the obstacle input of the tree's root stage:
#: (leaf output, size, reduction) in :data:`~.distance.LEAF_OUTPUTS` order; ``sum`` adds (an inactive slot adds
#: exact zeros), ``min`` keeps the smallest value (:data:`~.distance.NO_DISTANCE` when no slot is in use)
SUM_FIELDS: tuple[tuple[str, int, str], ...] = (("M3", 9, "sum"), ("f3", 3, "sum"), ("f_le3", 3, "sum"),
                                                ("L", 1, "sum"), ("contact", 1, "sum"), ("x", 1, "min"),
                                                ("E", 2, "sum"))
def fields_size(fields: tuple[tuple[str, int, str], ...]) -> int:
    """The values of a column of ``fields`` (:data:`SUM_FIELDS`, :func:`sum_fields`, :data:`CAPSULE_SUM_FIELDS`)."""
    return sum(size for _, size, _ in fields)


SUM_SIZE = fields_size(SUM_FIELDS)
assert tuple(name for name, _, _ in SUM_FIELDS) == tuple(LEAF_OUTPUTS)


#: one collision capsule's leaves reduced over all world slots: as :data:`SUM_FIELDS`, the metric and forcings in
#: the 6-D space of its ends
CAPSULE_SUM_FIELDS: tuple[tuple[str, int, str], ...] = (("M6", 36, "sum"), ("f6", 6, "sum"), ("f_le6", 6, "sum"),
                                                        *SUM_FIELDS[3:])
CAPSULE_SUM_SIZE = fields_size(CAPSULE_SUM_FIELDS)
assert tuple(name for name, _, _ in CAPSULE_SUM_FIELDS) == tuple(CAPSULE_LEAF_OUTPUTS)


def sum_fields(braking: bool) -> tuple[tuple[str, int, str], ...]:
    """The fields of a sphere's column: :data:`SUM_FIELDS`, and with ``braking`` (a planner with braking spheres,
    :mod:`fabgen.fabric.braking`) its :data:`~fabgen.fabric.braking.BRAKE_FIELDS` after them."""
    return SUM_FIELDS + (BRAKE_FIELDS if braking else ())


def sum_offsets(fields: tuple[tuple[str, int, str], ...] = SUM_FIELDS) -> dict[str, int]:
    """Offset of each entry of ``fields`` (:data:`SUM_FIELDS`, :data:`CAPSULE_SUM_FIELDS`) in a column."""
    out, k = {}, 0
    for name, size, _ in fields:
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

    def __init__(self, formulas: "LeafFormulas | None" = None, conventions: str = "fabgen",
                 influence: float | None = None, budgets: list[float] | None = None):
        super().__init__(formulas, conventions)
        #: the broad phase's influence distance [m] (the spec's; :func:`~.distance.within_influence`), or None
        self.influence = influence
        #: each obstacle sphere's braking budget [m/s^2] (:func:`~fabgen.fabric.braking.braking_budgets`)
        self.budgets = budgets or []
        #: whether any sphere brakes: the leaves take the budget and add the braking terms
        self.braking = any(b > 0 for b in self.budgets)

    @classmethod
    def from_spec(cls, spec: "PlannerSpec") -> "ObstacleLeaves":
        return cls(spec.formulas.get(cls.family), spec.conventions, spec.influence, braking_budgets(spec))

    @property
    def fields(self) -> tuple[tuple[str, int, str], ...]:
        """The fields of a sphere's column (:func:`sum_fields`)."""
        return sum_fields(self.braking)

    def slot_functions(self, world: World) -> list[tuple[str, ca.Function, ca.Function | None]]:
        """``(port, leaf, gate)`` of every world kind with at least one slot, in layout order: the leaf
        ``(p, pdot, slot, r, params) -> LEAF_OUTPUTS`` for one sphere and one slot, and its gate
        ``(p, pdot, slot, r) -> (approach, contact, x)`` where the family's energy vanishes on receding leaves
        (:attr:`~.base.LeafFamily.vanishes_receding`; else None): the C library evaluates the leaf only where
        the gate's ``approach`` is 1, the other leaves' outputs being exact zeros."""
        return [(kind.port, _dense(kind_leaf_function(self, kind, influence=self.influence, braking=self.braking)),
                 kind_leaf_function(self, kind, gate=True, influence=self.influence) if self.vanishes_receding
                 else None)
                for kind, slots in world.kinds if slots.shape[1] > 0]

    def capsule_functions(self, world: World) -> list[tuple[str, ca.Function, ca.Function | None]]:
        """As :meth:`slot_functions`, for a collision capsule (a per-sphere kind, :attr:`~fabgen.world.WorldKind.
        per_sphere`, acts on none): ``(port, leaf, gate)`` with the leaf
        ``(a, adot, b, bdot, slot, r, params) -> CAPSULE_LEAF_OUTPUTS`` and its gate
        ``(a, adot, b, bdot, slot, r) -> (approach, contact, x)``."""
        return [(kind.port, _dense(capsule_leaf_function(self, kind, influence=self.influence)),
                 capsule_leaf_function(self, kind, gate=True, influence=self.influence) if self.vanishes_receding
                 else None)
                for kind, slots in world.kinds if slots.shape[1] > 0 and not kind.per_sphere]

    def sphere_sums(self, points: list[TaskPoint], ctx: TreeContext,
                    leaves: list[tuple[str, ca.Function, ca.Function | None]]) -> ca.SX:
        """``SUM_SIZE x n`` (one column per collision sphere that checks obstacles, in spec order): the sums of
        the module docstring over every slot, each kind's leaf of ``leaves`` (:meth:`slot_functions` of
        ``ctx.world``) mapped serially over its slots."""
        args = [([pt.p, pt.pdot], sphere.radius)
                for pt, sphere in zip(points, ctx.spec.collision_spheres) if sphere.obstacles]
        return _sums(args, ctx, leaves, self.family, self.fields, self.budgets if self.braking else None)

    def capsule_sums(self, ends: list[tuple[TaskPoint, TaskPoint]], ctx: TreeContext,
                     leaves: list[tuple[str, ca.Function, ca.Function | None]]) -> ca.SX:
        """``CAPSULE_SUM_SIZE x n`` (one column per collision capsule, in spec order), as :meth:`sphere_sums`
        with the leaves of :meth:`capsule_functions`."""
        args = [([a.p, a.pdot, b.p, b.pdot], capsule.radius)
                for (a, b), capsule in zip(ends, ctx.spec.collision_capsules)]
        return _sums(args, ctx, leaves, f"{self.family}_capsule", CAPSULE_SUM_FIELDS)

    def contribute(self, ctx: TreeContext) -> Contribution:
        """Pull each sphere's column of ``ctx.obstacle_sums`` into q-space, and each capsule's column of
        ``ctx.capsule_sums`` with the stacked Jacobians ``[J_a; J_b]`` of its ends."""
        out = Contribution(ctx.zero_spec())
        sums = ctx.obstacle_sums
        at = sum_offsets()
        spheres = [k for k, s in enumerate(ctx.spec.collision_spheres) if s.obstacles]
        for col, k in enumerate(spheres if sums is not None and sums.shape[1] > 0 else []):
            s = sums[:, col]
            M3 = ca.reshape(s[at["M3"]:at["M3"] + 9], 3, 3)
            out.add(ctx.pull_point(ctx.points[k], M3, s[at["f3"]:at["f3"] + 3], s[at["f_le3"]:at["f_le3"] + 3],
                                   s[at["L"]]), s[at["contact"]], s[at["x"]], s[at["E"]:at["E"] + 2])
        at = sum_offsets(CAPSULE_SUM_FIELDS)
        for col, (a, b) in enumerate(ctx.capsule_ends):
            s = ctx.capsule_sums[:, col]
            M6 = ca.reshape(s[at["M6"]:at["M6"] + 36], 6, 6)
            out.add(WeightedSpec(M6, s[at["f6"]:at["f6"] + 6], s[at["f_le6"]:at["f_le6"] + 6], s[at["L"]]).pull(
                        ca.vertcat(a.J, b.J), ca.vertcat(a.Jdq, b.Jdq)),
                    s[at["contact"]], s[at["x"]], s[at["E"]:at["E"] + 2])
        return out


def _sums(args: list[tuple[list[ca.SX], float]], ctx: TreeContext,
          leaves: list[tuple[str, ca.Function, ca.Function | None]], name: str,
          fields: tuple[tuple[str, int, str], ...], budgets: list[float] | None = None) -> ca.SX:
    """``fields_size(fields) x len(args)``: per primitive (its point inputs and radius) its leaves over every slot, each kind's
    leaf mapped serially over its slots, the outputs added kind by kind and the distance ``x`` (output 5) the
    smallest. A per-sphere kind's (:attr:`~fabgen.world.WorldKind.per_sphere`) slot ``c`` acts on primitive ``c``
    only: its leaf is called once per primitive, on that slot. ``budgets``: each primitive's braking budget, the
    leaves' last input (leaves with braking terms, :func:`~.distance.kind_leaf_function`)."""
    n_fields = len(fields)
    if not args or not leaves:
        return ca.SX(fields_size(fields), 0)
    n_points = len(args[0][0])
    extra = [] if budgets is None else [n_points + 3]
    mapped = [(ctx.world.slots(port), None if by_port(port).per_sphere else
               leaf.map(f"{name}_{port}_slots", "serial", ctx.world.slots(port).shape[1],
                        [*range(n_points), n_points + 1, n_points + 2, *extra],
                        [i for i in range(n_fields) if i != 5]), leaf)
              for port, leaf, _ in leaves]
    columns = []
    for col, (points, radius) in enumerate(args):
        acc = [ca.SX(0)] * n_fields
        x_min = ca.SX(NO_DISTANCE)
        brake = [] if budgets is None else [budgets[col]]
        for slots, fn, leaf in mapped:
            # never_inline: one call node per primitive and kind; the C loops over the slots
            if fn is None:
                outs = leaf.call([*points, slots[:, col], radius, ctx.params, *brake], False, True)
            else:
                outs = fn.call([*points, slots, radius, ctx.params, *brake], False, True)
            x_min = ca.fmin(x_min, ca.mmin(outs[5]))   # x is per slot (not reduced by the map)
            acc = [a + o if i != 5 else a for i, (a, o) in enumerate(zip(acc, outs))]
        acc[5] = x_min
        columns.append(ca.vertcat(*(ca.reshape(a, -1, 1) for a in acc)))
    return ca.horzcat(*columns)
