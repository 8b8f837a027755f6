"""Segments in CasADi: the nearest points of a segment to a point and to another segment.

A robot capsule (:class:`fabgen.spec.CollisionCapsule`) is the segment ``c(t) = a + t (b - a)``, ``t in [0, 1]``,
swept by a ball of radius ``r``. Each world kind says where on that segment its slot is nearest
(:meth:`~fabgen.world.WorldKind.segment_parameter`) with the helpers here; the capsule's leaf is then the kind's own
point map at ``c(t*)`` (:func:`fabgen.fabric.leaves.distance.capsule_leaf_function`).

Segment-segment (the closest pair of ``p1 + s d1`` and ``p2 + t d2``, ``s, t in [0, 1]``): with ``r = p1 - p2``,
``A = d1 . d1``, ``E = d2 . d2``, ``F = d2 . r``, ``C = d1 . r``, ``B = d1 . d2`` and ``den = A E - B^2 >= 0``::

    s = clamp((B F - C E) / den, 0, 1)     (0 for parallel segments, den <= EPS_PARALLEL A E)
    t = (B s + F) / E,   then if t < 0: t = 0, s = clamp(-C / A, 0, 1);   if t > 1: t = 1, s = clamp((B - C) / A, 0, 1)

the unconstrained minimum of ``|p1 + s d1 - p2 - t d2|^2`` clamped to the square edge by edge (for a convex
quadratic, the minimum over the square lies on the edge the clamped solution names). Degenerate segments
(``A`` or ``E`` below :data:`EPS_LENGTH2`) are points.
"""

from __future__ import annotations

from typing import Any

#: squared length [m^2] below which a segment is a point
EPS_LENGTH2 = 1e-16
#: ``den <= EPS_PARALLEL A E`` (the squared sine of the segments' angle): parallel, ``s = 0``
EPS_PARALLEL = 1e-12


def _clamp01(x: Any) -> Any:
    import casadi as ca

    return ca.fmin(ca.fmax(x, 0.0), 1.0)


def _safe(x: Any, ok: Any) -> Any:
    """``x`` where ``ok``, else 1: a denominator that is never zero in the branch not taken."""
    import casadi as ca

    return ca.if_else(ok, x, 1.0)


def point_parameter(p: Any, a: Any, b: Any) -> Any:
    """``t`` of the point of segment ``a b`` nearest to ``p``: ``clamp((p - a) . e / |e|^2, 0, 1)``, ``e = b - a``
    (0 for a point segment)."""
    import casadi as ca

    e = b - a
    ee = ca.dot(e, e)
    long = ee > EPS_LENGTH2
    return ca.if_else(long, _clamp01(ca.dot(p - a, e) / _safe(ee, long)), 0.0)


def segment_parameters(p1: Any, q1: Any, p2: Any, q2: Any) -> tuple[Any, Any]:
    """``(s, t)`` of the closest pair of segments ``p1 q1`` and ``p2 q2`` (module docstring)."""
    import casadi as ca

    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    A, E, F, C, B = ca.dot(d1, d1), ca.dot(d2, d2), ca.dot(d2, r), ca.dot(d1, r), ca.dot(d1, d2)
    long1, long2 = A > EPS_LENGTH2, E > EPS_LENGTH2
    A_, E_ = _safe(A, long1), _safe(E, long2)
    den = A * E - B * B
    skew = den > EPS_PARALLEL * A * E
    s = ca.if_else(skew, _clamp01((B * F - C * E) / _safe(den, skew)), 0.0)
    t = (B * s + F) / E_
    s = ca.if_else(t < 0, _clamp01(-C / A_), ca.if_else(t > 1, _clamp01((B - C) / A_), s))
    t = _clamp01(t)
    # a point first segment: s = 0, t its parameter on the second; a point second: t = 0, s on the first
    s = ca.if_else(long1, ca.if_else(long2, s, _clamp01(-C / A_)), 0.0)
    t = ca.if_else(long2, ca.if_else(long1, t, _clamp01(F / E_)), 0.0)
    return s, t
