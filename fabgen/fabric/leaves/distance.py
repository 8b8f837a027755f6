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

**Moving sphere obstacle** (the relative differential map and dynamic pull of dynamic fabrics, as the
reference's ``DynamicDifferentialMap`` / ``Spec.dynamic_pull``). For a collision sphere of radius ``r`` at ``p``
and an obstacle of radius ``r_o`` at ``o(t)`` with velocity ``odot`` and acceleration ``oddot``, the leaf lives in
the obstacle's frame, on the relative position ``d = p - o`` and velocity ``ddot_rel = pdot - odot``::

    x = |d| / (r_o + r) - 1,     g = u / (r_o + r),     u = d / |d|
    xdot = g . (pdot - odot)
    c = (|pdot - odot|^2 - (u . (pdot - odot))^2) / ((r_o + r) |d|)
    a_ref = oddot

so ``xddot = g . (pddot - oddot) + c`` and ``m xddot + f = 0`` reads ``M3 pddot + f3 = 0`` in the sphere's space
with ``f3 = g (f + m c) - M3 oddot``. With ``odot = oddot = 0`` every term is today's static leaf, bit for bit.
An obstacle approaching a resting robot has ``xdot < 0``: its leaf is active (metric and repulsion) even with
``qdot = 0``.

Near contact the leaf is evaluated at ``x = X_FLOOR`` with ``|d|`` in the curvature replaced by the centre
distance at the floor, ``(1 + X_FLOOR)(r_o + r)`` (the real ``|d|`` goes to 0 when the centres meet).

Self-collision uses the same map in the space of ``d = p_i - p_j`` against a sphere of radius ``r_j`` at rest at
the origin (:func:`sphere_distance_function` with ``moving=False``).
"""

from __future__ import annotations

import casadi as ca

from ...params import N_PARAMS
from .base import X_FLOOR, LeafFamily

#: value of the distance output for an inactive slot
NO_DISTANCE = 1e6
#: the smallest centre distance the maps divide by (coincident centres)
EPS_DISTANCE = 1e-9
LEAF_OUTPUTS = ["M3", "f3", "f_le3", "L", "contact", "x"]


def point_leaf_terms(family: LeafFamily, active: ca.SX, x_raw: ca.SX, x: ca.SX, g: ca.SX, xdot: ca.SX,
                     curvature: ca.SX, params: ca.SX, a_ref: ca.SX | None = None) -> list[ca.SX]:
    """``[M3, f3, f_le3, L, contact, x_raw]`` of one leaf pulled into a sphere's 3-D space (module docstring).

    ``x`` is the (floored) task variable the leaf is evaluated at and ``x_raw`` the true one (reported, and
    ``<= 0`` is a contact); every output is zero, and the distance :data:`NO_DISTANCE`, where ``active`` is 0.
    """
    leaf = family.scalar(x, xdot, params)
    m = leaf.M
    M3 = m * (g @ g.T)
    f3, fle3 = g * (leaf.f + m * curvature), g * (leaf.f_le + m * curvature)
    if a_ref is not None:
        Ma = M3 @ a_ref
        f3, fle3 = f3 - Ma, fle3 - Ma
    outs = [ca.if_else(active, e, ca.SX.zeros(e.shape)) for e in (M3, f3, fle3, leaf.L)]
    return outs + [ca.if_else(active, x_raw <= 0, 0), ca.if_else(active, x_raw, NO_DISTANCE)]


def sphere_distance_function(family: LeafFamily, moving: bool = True) -> ca.Function:
    """``(p, pdot, other, r, params) -> (M3, f3, f_le3, L, contact, x)`` for one sphere-sphere leaf.

    ``other`` is an obstacle slot of the layout, ``[o; r_o; odot; oddot]`` (10 values), or with
    ``moving=False`` a sphere at rest ``[o; r_o]`` (4 values).
    """
    p, pdot = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3)
    other, r = ca.SX.sym("other", 10 if moving else 4), ca.SX.sym("r")
    th = ca.SX.sym("params", N_PARAMS)
    o, r_o = other[:3], other[3]
    v_rel = pdot - other[4:7] if moving else pdot
    active = r_o > 0
    denom = ca.if_else(active, r_o + r, 1.0)
    d = p - o
    dist = ca.fmax(ca.norm_2(d), EPS_DISTANCE)
    u = d / dist
    g = u / denom
    x_raw = dist / denom - 1
    # the centre distance the leaf is evaluated at: |d|, or the floor's (x = max(x_raw, X_FLOOR))
    dist_leaf = ca.fmax(dist, (1 + X_FLOOR) * denom)
    x = dist_leaf / denom - 1
    curv = (ca.dot(v_rel, v_rel) - ca.dot(u, v_rel) ** 2) / (denom * dist_leaf)
    outs = point_leaf_terms(family, active, x_raw, x, g, ca.dot(g, v_rel), curv, th,
                            other[7:10] if moving else None)
    return ca.Function(f"{family.family}_sphere_leaf", [p, pdot, other, r, th], outs,
                       ["p", "pdot", "other", "r", "params"], LEAF_OUTPUTS)
