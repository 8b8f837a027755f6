"""Sphere-distance leaves in the 3-D space of a sphere centre, shared by obstacles and self-collision.

For a collision sphere of radius ``r`` at ``p`` and a sphere of radius ``r_o`` at ``o``::

    x = |p - o| / (r_o + r) - 1,     g = dx/dp = u / (r_o + r),     u = (p - o) / |p - o|

so ``xdot = g . pdot``, and the curvature of the map is
``pdot^T (d^2 x / dp^2) pdot = (|pdot|^2 - (u . pdot)^2) / ((r_o + r) |p - o|)``. The leaf spec
``(m, f, f_le)`` is pulled into the sphere's 3-D space::

    M3 = m g g^T,   f3 = g (f + m c),   f_le3 = g (f_le + m c),   c = pdot^T (d^2 x/dp^2) pdot

and summed over obstacle slots there, so each sphere is pulled into q-space once, with its Jacobian
computed once for all its leaves. A slot with ``r_o <= 0`` contributes exactly zero.

Near and inside contact (``x < X_FLOOR``) the leaf is evaluated as at the floor along the same direction:
``x = X_FLOOR`` and the curvature with ``|p - o|`` replaced by ``(1 + X_FLOOR)(r_o + r)``, the centre distance
at the floor (the real ``|p - o|`` goes to 0 when the centres meet, which would make ``c`` unbounded). Both are
continuous at ``x = X_FLOOR``, and every term stays within the leaf's values at the floor. ``x <= 0`` is a
contact: the contact output is 1.
"""

from __future__ import annotations

import casadi as ca

from ...params import N_PARAMS
from .base import X_FLOOR, LeafFamily


def sphere_distance_function(family: LeafFamily) -> ca.Function:
    """``(p, pdot, other = [o; r_o], r, params) -> (M3, f3, f_le3, L, contact, x)`` for one leaf."""
    p, pdot = ca.SX.sym("p", 3), ca.SX.sym("pdot", 3)
    other, r = ca.SX.sym("other", 4), ca.SX.sym("r")
    th = ca.SX.sym("params", N_PARAMS)
    o, r_o = other[:3], other[3]
    active = r_o > 0
    denom = ca.if_else(active, r_o + r, 1.0)
    d = p - o
    dist = ca.fmax(ca.norm_2(d), 1e-9)
    u = d / dist
    g = u / denom
    x_raw = dist / denom - 1
    # the centre distance the leaf is evaluated at: |p - o|, or the floor's (x = max(x_raw, X_FLOOR))
    dist_leaf = ca.fmax(dist, (1 + X_FLOOR) * denom)
    x = dist_leaf / denom - 1
    xdot = ca.dot(g, pdot)
    curv = (ca.dot(pdot, pdot) - ca.dot(u, pdot) ** 2) / (denom * dist_leaf)
    leaf = family.scalar(x, xdot, th)
    m = leaf.M
    outs = [m * (g @ g.T), g * (leaf.f + m * curv), g * (leaf.f_le + m * curv), leaf.L]
    outs = [ca.if_else(active, e, ca.SX.zeros(e.shape)) for e in outs]
    contact = ca.if_else(active, x_raw <= 0, 0)
    x_report = ca.if_else(active, x_raw, 1e6)
    return ca.Function(f"{family.family}_sphere_leaf", [p, pdot, other, r, th],
                       outs + [contact, x_report],
                       ["p", "pdot", "other", "r", "params"], ["M3", "f3", "f_le3", "L", "contact", "x"])
