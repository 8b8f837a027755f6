"""Distance leaves in the 3-D space of a collision sphere's centre: the shared pull of a scalar leaf into that
space, and the sphere-sphere leaf (moving sphere obstacles and self-collision).

**Point leaf.** A scalar leaf ``(m, f, f_le, L)`` on a distance map ``x = phi(p)`` with gradient ``g = dx/dp``
and curvature ``c = pdot_rel^T (d^2 x / dp^2) pdot_rel`` is pulled into the sphere's 3-D space::

    M3 = m g g^T,   f3 = g (f + m c) - M3 a_ref,   f_le3 = g (f_le + m c) - M3 a_ref

where ``a_ref`` is the acceleration of the frame the map lives in (a moving obstacle's; zero for static
geometry) and ``xdot = g . pdot_rel``. Leaves are summed over slots in this space, so each collision sphere is
pulled into q-space once, with its Jacobian computed once for all its leaves. An inactive slot contributes
exactly zero; ``x <= 0`` is a contact (the contact output is 1). Near and inside contact (``x < X_FLOOR``) every
kind evaluates its leaf as at the floor along the same direction (see each map).

**Kinds.** Each world kind (:mod:`fabgen.world`) owns its map: :meth:`~fabgen.world.WorldKind.leaf_map` gives
``x``, ``g``, ``xdot``, ``c`` and ``a_ref`` of a collision sphere against one slot, and :func:`kind_leaf_function`
makes the leaf of it. A moving leaf (a moving sphere or capsule, ``a_ref`` given) enters the system energy's
coefficient ``alpha_le`` (its ``E`` output) as the leaf of the obstacle at rest where it is (its terms at
``xdot_s = g . pdot``, the robot's own approach): a moving leaf's Lagrangian depends on time through the
obstacle's motion and has no conserved energy in joint space (the attractor's is left out for the same kind
of reason). With the full moving leaf, ``alpha_le`` diverged when the robot was slow and the obstacle
approached (the denominator ``m (g . pdot)^2`` -> 0 while ``xdot`` did not), giving a damping ``beta`` that
cancelled the repulsion and command reversals at the control period (docs/world.md). At rest the two
evaluations coincide. With the reference's conventions (the family's ``conventions``, the spec's) the moving
leaf enters ``alpha_le`` as itself, in its obstacle's relative coordinates (``xdot_s = xdot``), each leaf with
its own obstacle's motion, and its curvature term in full (no static share).

**Capsules.** A robot capsule (the segment ``a b`` of two task points swept by a ball of radius ``r``) meets a
slot at the point ``c = (1 - t) a + t b`` of its axis that the kind names
(:meth:`~fabgen.world.WorldKind.segment_parameter`); its leaf is the kind's point map at ``c`` with velocity
``cdot = (1 - t) adot + t bdot``, pulled into the 6-D space of ``(a, b)`` with ``w = (1 - t, t)``::

    M6 = (w w^T) kron M3,   f6 = w kron f3,   f_le6 = w kron f_le3

(:func:`capsule_leaf_function`). At the nearest point the distance's derivative is that of the point map with
``t`` held fixed (the envelope theorem: ``d x / d a = (1 - t) g``, ``d x / d b = t g``), so ``x``, its gradient
and ``xdot`` are exact; the curvature is the point map's at fixed ``t``, which leaves out the (negative
semi-definite) share of the nearest point sliding along the axis.

**Broad phase.** With the spec's ``influence`` a slot of a bounded kind acts on a collision sphere or capsule
only where the ball holding it is within that clearance (:func:`within_influence`); farther, the leaf is
inactive (exact zeros, as a disabled slot), and the generated C does not evaluate it at all. The leaves'
long-range tail beyond the influence is the error this trades for cost (docs/world.md measures it).

Self-collision uses the same map in the space of ``d = p_i - p_j`` against a sphere of radius ``r_j`` at rest at
the origin (:func:`sphere_distance_function` with ``moving=False``).
"""

from __future__ import annotations

import casadi as ca

from ...params import N_PARAMS
from ...world import LeafMap, WorldKind
from ...world.segment import point_parameter
from ...world.sphere import sphere_map
from ..braking import BRAKE_FIELDS, braking_terms
from .family import X_FLOOR, LeafFamily

#: value of the distance output for an inactive slot
NO_DISTANCE = 1e6
LEAF_OUTPUTS = ["M3", "f3", "f_le3", "L", "contact", "x", "E"]
#: the outputs a leaf of a planner with braking spheres adds (:func:`kind_leaf_function`)
BRAKING_OUTPUTS = [name for name, _, _ in BRAKE_FIELDS]
#: outputs of a capsule's leaf (:func:`capsule_leaf_function`): the first three in the 6-D space of its ends
CAPSULE_LEAF_OUTPUTS = ["M6", "f6", "f_le6", "L", "contact", "x", "E"]
#: leaf Functions merge common subexpressions (the powers x^beta of a moving leaf's two evaluations, among
#: others): cheap on these small graphs, and they run once per slot
LEAF_OPTIONS = {"cse": True}

#: outputs of a leaf's gate (:func:`point_leaf_terms` with ``gate=True``)
GATE_OUTPUTS = ["approach", "contact", "x"]


def point_leaf_terms(family: LeafFamily, m: LeafMap, params: ca.SX, pdot: ca.SX, gate: bool = False) -> list[ca.SX]:
    """``[M3, f3, f_le3, L, contact, x_raw, E]`` of one leaf on the map ``m`` pulled into a sphere's 3-D space
    (module docstring), ``pdot`` the sphere's own velocity.

    The leaf is evaluated at ``m.x`` (floored) and reports ``m.x_raw`` (``<= 0`` is a contact); every output is
    zero, and the distance :data:`NO_DISTANCE`, where ``m.active`` is 0. A moving kind's curvature term enters
    times its ``m.curvature_share`` (fabgen's conventions) or in full (the family's ``conventions`` is
    ``reference``). ``E = [m_s xdot_s^2, xdot_s (f_s - f_le_s)]`` is the leaf's part of the system energy's
    coefficient ``alpha_le``, ``m_s, f_s, f_le_s`` the leaf's terms at ``xdot_s``: by fabgen's conventions
    ``xdot_s = g . pdot`` (the pulled ``qdot^T M_q qdot`` and ``qdot^T (f_q - f_le_q)`` of the leaf at rest,
    which is ``xdot`` for static geometry and for a moving obstacle the leaf of that obstacle at rest where it
    is); by the reference's ``xdot_s = xdot``, the leaf in its obstacle's relative coordinates (the same pulled
    terms with ``qdot`` relative to the obstacle: the frame's acceleration ``a_ref`` enters ``f3`` and ``f_le3``
    alike and cancels, as do the curvature terms).

    With ``gate=True``: ``[approach, contact, x_raw]`` instead, where ``approach`` is 0 when the leaf's outputs
    other than ``contact`` and ``x`` are exactly zero for a family whose energy vanishes on receding leaves
    (:attr:`LeafFamily.vanishes_receding`): an inactive slot, or ``xdot > 0`` and ``g . pdot > 0`` (the leaf and,
    for a moving obstacle, its at-rest energy terms both receding). The C library evaluates the gate first and
    the leaf only where ``approach`` is 1; the gate needs no parameter.
    """
    active, x_raw, g, xdot = m.active, m.x_raw, m.g, m.xdot
    if gate:
        receding = ca.logic_and(xdot > 0, ca.dot(g, pdot) > 0)
        return [ca.logic_and(active, ca.logic_not(receding)), ca.if_else(active, x_raw <= 0, 0),
                ca.if_else(active, x_raw, NO_DISTANCE)]
    reference = family.conventions == "reference"
    curvature = m.curvature if m.curvature_share is None or reference else m.curvature_share * m.curvature
    leaf = family.scalar(m.x, xdot, params)
    M = leaf.M
    M3 = M * (g @ g.T)
    f3, fle3 = g * (leaf.f + M * curvature), g * (leaf.f_le + M * curvature)
    gp = xdot if reference else ca.dot(g, pdot)
    at_rest = leaf
    if m.a_ref is not None:
        Ma = M3 @ m.a_ref
        f3, fle3 = f3 - Ma, fle3 - Ma
        if not reference:
            at_rest = family.scalar(m.x, gp, params)
    energy = ca.vertcat(at_rest.M * gp ** 2, gp * (at_rest.f - at_rest.f_le))
    outs = [ca.if_else(active, e, ca.SX.zeros(e.shape)) for e in (M3, f3, fle3, leaf.L)]
    return outs + [ca.if_else(active, x_raw <= 0, 0), ca.if_else(active, x_raw, NO_DISTANCE),
                   ca.if_else(active, energy, ca.SX.zeros(2))]


def within_influence(kind: WorldKind, slot: ca.SX, a: ca.SX, b: ca.SX | None, r: ca.SX | float,
                     influence: float | None) -> ca.SX | None:
    """The broad phase's test of one slot against a collision sphere (centre ``a``, ``b`` None) or capsule (axis
    ``a b``) of radius ``r``: 1 where the ball holding the slot (:meth:`~fabgen.world.WorldKind.bound`, centre
    ``c``, reach ``R``) is within ``influence`` of it, ``|c - a| <= R + r + influence`` (for a capsule the distance
    of ``c`` from its axis); None where every slot acts (no influence, or an unbounded kind). The leaf is
    inactive where it is 0, which the generated C reproduces by not evaluating it (its own test, with a margin,
    is conservative: the leaf's test decides)."""
    ball = kind.bound(slot) if influence is not None else None
    if ball is None:
        return None
    centre, reach = ca.vertcat(*[ball[0][i] for i in range(3)]), ball[1]
    nearest = a if b is None else a + point_parameter(centre, a, b) * (b - a)
    within = ca.fmax(reach, 0.0) + r + influence
    return ca.sumsqr(centre - nearest) <= within * within


def _within(m: LeafMap, near: ca.SX | None) -> LeafMap:
    """``m`` inactive where the broad phase's test ``near`` (:func:`within_influence`) is 0."""
    return m if near is None else m._replace(active=ca.logic_and(m.active, near))


def kind_leaf_function(family: LeafFamily, kind: WorldKind, gate: bool = False,
                       influence: float | None = None, braking: bool = False) -> ca.Function:
    """``(p, pdot, slot, r, params) -> (M3, f3, f_le3, L, contact, x, E)``: the leaf of ``family`` on the map of
    ``kind`` for one collision sphere and one slot (``gate``: its gate ``(p, pdot, slot, r) -> (approach,
    contact, x)``, :func:`point_leaf_terms`), inactive beyond the ``influence`` distance
    (:func:`within_influence`). With ``braking`` (a planner with braking spheres, :mod:`fabgen.fabric.braking`)
    the leaf takes the sphere's braking budget ``brake`` after ``params`` and adds the braking terms
    ``(Mb3, b3)`` (:data:`BRAKING_OUTPUTS`). The Function is ``<family>_<kind>_leaf`` (or ``_gate``)."""
    p, pdot = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3)
    slot, r = ca.SX.sym(kind.symbol, kind.stride), ca.SX.sym("r")
    th = ca.SX.sym("params", N_PARAMS)
    m = _within(kind.leaf_map(p, pdot, slot, r, X_FLOOR), within_influence(kind, slot, p, None, r, influence))
    outs = point_leaf_terms(family, m, th, pdot, gate)
    if braking and not gate:
        brake = ca.SX.sym("brake")
        return ca.Function(f"{family.family}_{kind.name}_leaf", [p, pdot, slot, r, th, brake],
                           outs + braking_terms(m, brake), ["p", "pdot", kind.symbol, "r", "params", "brake"],
                           LEAF_OUTPUTS + BRAKING_OUTPUTS, LEAF_OPTIONS)
    return leaf_function(f"{family.family}_{kind.name}", [p, pdot, slot, r, th],
                         ["p", "pdot", kind.symbol, "r", "params"], outs, gate)


def capsule_map(kind: WorldKind, a: ca.SX, adot: ca.SX, b: ca.SX, bdot: ca.SX, slot: ca.SX,
                r: ca.SX) -> tuple[ca.SX, ca.SX, LeafMap]:
    """``(t, cdot, map)``: where the capsule ``a b`` (radius ``r``) is nearest the slot, the velocity of that
    point with ``t`` held fixed, and the kind's point map there (module docstring)."""
    t = kind.segment_parameter(a, b, slot)
    c, cdot = (1 - t) * a + t * b, (1 - t) * adot + t * bdot
    return t, cdot, kind.leaf_map(c, cdot, slot, r, X_FLOOR)


def capsule_leaf_function(family: LeafFamily, kind: WorldKind, gate: bool = False,
                          influence: float | None = None) -> ca.Function:
    """``(a, adot, b, bdot, slot, r, params) -> (M6, f6, f_le6, L, contact, x, E)``: the leaf of ``family`` for one
    robot capsule (ends ``a``, ``b``, radius ``r``) and one slot of ``kind`` (module docstring); ``gate``: its gate
    ``(a, adot, b, bdot, slot, r) -> (approach, contact, x)``. The Function is ``<family>_<kind>_capsule_leaf``
    (or ``_gate``)."""
    a, adot, b, bdot = (ca.SX.sym(n, 3) for n in ("a", "adot", "b", "bdot"))
    slot, r = ca.SX.sym(kind.symbol, kind.stride), ca.SX.sym("r")
    th = ca.SX.sym("params", N_PARAMS)
    t, cdot, m = capsule_map(kind, a, adot, b, bdot, slot, r)
    m = _within(m, within_influence(kind, slot, a, b, r, influence))
    outs = point_leaf_terms(family, m, th, cdot, gate)
    if not gate:
        w = ca.vertcat(1 - t, t)
        outs = [ca.kron(w @ w.T, outs[0]), ca.kron(w, outs[1]), ca.kron(w, outs[2]), *outs[3:]]
    name = f"{family.family}_{kind.name}_capsule"
    names = ["a", "adot", "b", "bdot", kind.symbol, "r", "params"]
    if gate:
        return ca.Function(f"{name}_gate", [a, adot, b, bdot, slot, r], outs, names[:-1], GATE_OUTPUTS,
                           LEAF_OPTIONS)
    return ca.Function(f"{name}_leaf", [a, adot, b, bdot, slot, r, th], outs, names, CAPSULE_LEAF_OUTPUTS,
                       LEAF_OPTIONS)


def sphere_distance_function(family: LeafFamily, moving: bool = True, gate: bool = False) -> ca.Function:
    """The sphere-sphere leaf (:mod:`fabgen.world.sphere`): ``other`` an obstacle slot ``[o; r_o; odot; oddot]``
    (10 values) or, ``moving=False``, a sphere at rest ``[o; r_o]`` (4 values: self-collision)."""
    p, pdot = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3)
    other, r = ca.SX.sym("other", 10 if moving else 4), ca.SX.sym("r")
    th = ca.SX.sym("params", N_PARAMS)
    m = sphere_map(p, pdot, other, r, X_FLOOR, moving)
    outs = point_leaf_terms(family, m, th, pdot, gate)
    return leaf_function(f"{family.family}_sphere", [p, pdot, other, r, th], ["p", "pdot", "other", "r", "params"],
                         outs, gate)


def leaf_function(name: str, inputs: list[ca.SX], names: list[str], outs: list[ca.SX], gate: bool) -> ca.Function:
    """The Function ``<name>_leaf`` of a leaf's outputs, or with ``gate`` ``<name>_gate`` of its gate outputs
    (without the parameter input, the last)."""
    if gate:
        return ca.Function(f"{name}_gate", inputs[:-1], outs, names[:-1], GATE_OUTPUTS, LEAF_OPTIONS)
    return ca.Function(f"{name}_leaf", inputs, outs, names, LEAF_OUTPUTS, LEAF_OPTIONS)
