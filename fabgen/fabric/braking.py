"""Braking: a mobile manipulator's collision spheres keep the distance they need to stop within the base's
acceleration limit, so that the base never drives itself or its arm into what the planner knows.

The fabric's obstacle barrier (:mod:`fabgen.fabric.leaves.obstacles`) repels with a metric that grows near
contact, and the planner's output is then scaled to the base's acceleration limit (:func:`fabgen.fabric.tree.
capped`): a base that reaches an obstacle at speed needs more deceleration than the limit allows once it is
inside its braking distance, and the capped output drives it in. Braking is designed on that distance.

**The braking law.** For a collision sphere of a planner on a mobile base (every sphere: the base's footprint
spheres and the arm's, which the base carries as fast as itself) and one world slot, with the slot's map ``x``
(:class:`~fabgen.world.LeafMap`, ``x = s / l - 1`` for the surface distance ``s`` of the sphere's centre, so
``l = 1 / |dx/dp|``), the gap in metres ``G = l x``, its direction ``n = l dx/dp``, the approach speed
``v = -l xdot`` (relative to a moving slot), the budget ``a_b = BRAKING_SHARE * a_max`` (``a_max`` the base's ``max_acceleration.linear``) and the margin
``m = BRAKING_MARGIN``: the constant deceleration that stops the sphere with the gap at ``m`` is::

    a_stop = v^2 / (2 e),   e = max(G - m, E_FLOOR),   rho = a_stop / a_b          (v > 0; else rho = 0)

``rho = 1`` is the braking curve ``v^2 = 2 a_b (G - m)``: a base at speed ``v`` must start braking at the gap
``m + v^2 / (2 a_b)``; at the base's top speed ``v_max`` that is ``BRAKING_MARGIN + v_max^2 / (2 a_b)`` (1.05 m
for the Boxer's 1 m/s and 1 m/s^2). The budget leaves ``a_max - a_b`` of the limit: a base that overshoots the
curve (``rho`` up to ``1 / BRAKING_SHARE``) still stops within the limit.

**The term.** Each (sphere, slot) pair asks for the gap's acceleration ``G'' = a_stop`` with the weight
``w = BRAKING_WEIGHT * min((rho - RHO_ON)^+ / (1 - RHO_ON), RHO_MAX)^BRAKING_POWER``: zero far from the curve
(``rho <= RHO_ON``), ``BRAKING_WEIGHT`` on it. In the sphere's space ``G'' = n . (pddot - a_ref) + l c`` (``c``
the map's curvature term, ``a_ref`` a moving slot's acceleration), so the pair adds ``M_b = w n n^T`` and
``b = w n (min(a_stop, a_max) - l c + n . a_ref)`` to its sphere's sums (:data:`BRAKE_FIELDS`; no more than the
limit is asked: the output is capped at it). The root combines them with the speed-controlled acceleration
``a_sc`` of the fabric, after the speed control (whose energy regulation would otherwise give back the braking), as the
least-squares compromise in the forced fabric's metric ``W`` (``M_f``; ``J_u^T M_f J_u`` in a differential
drive's actuated velocities ``u``, :mod:`fabgen.fabric.nonholonomic`)::

    (W + sum_k A_k^T M_b,k A_k) a = W a_sc + sum_k A_k^T (b_k - M_b,k d_k)

(solved for the correction ``a - a_sc``, :func:`braked`)

with ``A_k`` the sphere's Jacobian (``J_k``, resp. ``J_k J_u``) and ``d_k`` its drift (``Jdot_k qdot``, resp. plus
``J_k Jdot_u u``). Where no pair weighs anything the output is ``a_sc`` exactly. A fixed-base planner has no
braking, nor does one with ``base.braking: false`` or ``conventions: reference``.

**What it does not do.** The law acts on approach speed: a stopped robot that the attractor pushes slowly
towards a goal behind an obstacle (a quasi-static push) is left to the obstacle barrier; and the budget is the
base's, also for the arm's own motion (conservative: an arm near an obstacle approaches it no faster than the
base could stop).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from .linalg import cholesky_solve

if TYPE_CHECKING:
    from ..spec import PlannerSpec
    from ..world import LeafMap

#: the share of the base's linear acceleration limit that braking plans with
BRAKING_SHARE = 0.5
#: the gap [m] at which the braking law stops a sphere
BRAKING_MARGIN = 0.05
#: the smallest usable gap [m] of the braking law (below it the law asks the most it can)
E_FLOOR = 1e-3
#: the braking ratio where the weight starts to grow, the weight at the braking curve and its power, and the
#: largest (scaled) ratio it grows with
RHO_ON = 0.5
BRAKING_WEIGHT = 1000.0
BRAKING_POWER = 2
RHO_MAX = 4.0
#: the fields a braking sphere's sums gain (name, size, reduction), after the obstacle leaves' own
BRAKE_FIELDS: tuple[tuple[str, int, str], ...] = (("Mb3", 9, "sum"), ("b3", 3, "sum"))


def braking_budgets(spec: "PlannerSpec") -> list[float]:
    """``a_b`` [m/s^2] of each collision sphere that checks obstacles, in spec order: ``BRAKING_SHARE`` of the
    base's ``max_acceleration.linear`` on a mobile base (``base.braking``, the default), else 0 (module
    docstring)."""
    spheres = [s for s in spec.collision_spheres if s.obstacles]
    if spec.base is None or not spec.base.braking or spec.conventions == "reference":
        return [0.0] * len(spheres)
    budget = BRAKING_SHARE * float(spec.base.max_acceleration.linear)
    reach = braking_start(float(spec.base.max_velocity.linear), budget)
    if spec.influence is not None and spec.influence < reach:
        from ..spec import SpecError

        raise SpecError(f"influence: {spec.influence:g} m is less than the {reach:.3g} m at which braking starts at "
                        f"the base's top speed (fabgen.fabric.braking); give at least {reach:.3g}, leave it out, or "
                        "set base.braking: false")
    return [budget] * len(spheres)


def braking_start(speed: float, budget: float) -> float:
    """The gap [m] at which the braking term of a sphere approaching at ``speed`` starts to weigh (``rho =
    RHO_ON``): the broad phase's influence must reach that far."""
    return BRAKING_MARGIN + speed * speed / (2.0 * budget * RHO_ON)


def braking_distance(speed: float, budget: float) -> float:
    """The gap [m] at which a sphere approaching at ``speed`` [m/s] starts braking with ``budget`` [m/s^2]."""
    return BRAKING_MARGIN + speed * speed / (2.0 * budget)


def braking_terms(m: "LeafMap", brake: ca.SX) -> list[ca.SX]:
    """``[M_b (3 x 3), b (3)]`` of one collision sphere and one slot (module docstring), exact zeros where the
    slot is inactive, the sphere recedes or its budget ``brake`` is 0."""
    norm = ca.fmax(ca.norm_2(m.g), 1e-12)
    ell = 1.0 / norm
    n = m.g * ell
    gap = ell * m.x_raw
    v = -ell * m.xdot
    e = ca.fmax(gap - BRAKING_MARGIN, E_FLOOR)
    on = ca.logic_and(ca.logic_and(m.active, v > 0), brake > 0)
    a_stop = v * v / (2.0 * e)
    rho = a_stop / ca.fmax(brake, 1e-12)
    w = BRAKING_WEIGHT * ca.fmin(ca.fmax(rho - RHO_ON, 0.0) / (1.0 - RHO_ON), RHO_MAX) ** BRAKING_POWER
    target = ca.fmin(a_stop, brake / BRAKING_SHARE) - ell * m.curvature   # never more than the limit
    if m.a_ref is not None:
        target = target + ca.dot(n, m.a_ref)
    Mb, b = w * (n @ n.T), w * target * n
    return [ca.if_else(on, Mb, ca.SX.zeros(3, 3)), ca.if_else(on, b, ca.SX.zeros(3))]


def braked(a_sc: ca.SX, W: ca.SX, terms: list[tuple[ca.SX, ca.SX, ca.SX, ca.SX]], floor: float) -> ca.SX:
    """The braked acceleration (module docstring): ``a_sc`` and its metric ``W``, and per braking sphere
    ``(M_b, b, A, d)``; ``a_sc`` itself where every ``M_b`` is zero."""
    if not terms:
        return a_sc
    # solved for the correction: (W + S) delta = sum_k A_k^T (b_k - M_b,k (A_k a_sc + d_k)), a = a_sc + delta
    # (the same solution; W a_sc is never formed, whose rounding an ill-conditioned W near contact amplifies)
    lhs, rhs, weight = W, ca.SX.zeros(a_sc.shape[0]), ca.SX(0)
    for Mb, b, A, d in terms:
        lhs = lhs + A.T @ Mb @ A
        rhs = rhs + A.T @ (b - Mb @ (A @ a_sc + d))
        weight = weight + ca.trace(Mb)
    return ca.if_else(weight > 0, a_sc + cholesky_solve(lhs, rhs, floor), a_sc)
