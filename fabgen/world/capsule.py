"""Capsules (a pipe, a bar, a person's forearm, a link of another robot): the end points ``a = (ax, ay, az)`` and
``b = (bx, by, bz)`` [m] of the axis, the radius [m], and the capsule's velocity ``vx, vy, vz`` [m/s] and
acceleration ``wx, wy, wz`` [m/s^2] (a translation of the whole capsule) per slot; rows of 7 are capsules at rest.
A radius <= 0 disables a slot; ``a = b`` is a sphere.

**Map**: the sphere's (:mod:`.sphere`) against the nearest point of the axis. With ``e = b - a``,
``t = clamp((p - a) . e / |e|^2, 0, 1)``, ``c = a + t e``, ``d = p - c``, ``v = pdot - vel`` the velocity relative
to the capsule and ``r_c`` its radius::

    x = |d| / (r_c + r) - 1,     g = u / (r_c + r),     u = d / |d|,     xdot = g . v,     a_ref = acc
    c = s (|v|^2 - k (e_hat . v)^2 - (u . v)^2) / ((r_c + r) |d|)

where ``k = 1`` when the nearest point lies inside the segment (``0 < t < 1``: the Hessian of the distance to a
line, ``(I - e_hat e_hat^T - u u^T) / |d|``) and ``k = 0`` at an end (the distance to a point), and ``s`` the
static share of a moving sphere obstacle (:func:`~.sphere.static_share`, returned apart as the map's
``curvature_share``). The gradient is ``u`` in both
cases (``d`` is orthogonal to the axis inside), so the distance is C^1 where the nearest feature changes; near
contact ``|d|`` in the curvature is its floor value ``(1 + x_floor)(r_c + r)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .kind import (MARKER_CYLINDER, LeafMap, WorldKind, circle, fields_of, finite_scale, num,
                   rotation_to, vec)
from .segment import segment_parameters
from .sphere import EPS_DISTANCE, static_share


def capsule_outline(a: np.ndarray, b: np.ndarray, r: float) -> list[np.ndarray]:
    """The outline of a capsule projected into a view (``a``, ``b`` its projected ends): the circles at its ends
    and the two sides between them."""
    out = [circle(a, r), circle(b, r)]
    e = b - a
    if np.linalg.norm(e) > 0:
        side = np.array([-e[1], e[0]]) / np.linalg.norm(e) * r
        out += [np.array([a + side, b + side]), np.array([a - side, b - side])]
    return out


class Capsule(WorldKind):
    name, port, count, slot, order = "capsule", "capsules", "n_capsules", "capsule", 3
    spec_field, limit = "max_capsules", 100
    stride, static_stride = 13, 7
    fields = ("ax", "ay", "az", "bx", "by", "bz", "radius", "vx", "vy", "vz", "wx", "wy", "wz")
    unused = (0.0, 0.0, -1000.0, 0.0, 0.0, -1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    symbol = "capsule"
    cpp_type = "Capsule"
    cpp_doc = ("A capsule: the end points a and b of its axis [m], its radius [m] (radius <= 0 disables the slot), "
               "and the velocity [m/s] and acceleration [m/s^2] of the whole capsule: {ax, .., bz, radius} is one "
               "at rest.")
    doc = ("capsules, per slot the axis end points ax, ay, az and bx, by, bz [m], the radius [m], the velocity vx, vy, "
           "vz [m/s] and acceleration wx, wy, wz [m/s^2] of the whole capsule; radius <= 0 disables a slot")
    rgba = (0.3, 0.5, 0.8, 1.0)
    c_random_slot = """\
for (i = 0; i < 3; ++i) slot[i] = i < 2 ? uniform(-0.8, 0.8) : uniform(0.0, 1.2);
for (i = 3; i < 6; ++i) slot[i] = chance(0.1) ? slot[i - 3] : slot[i - 3] + uniform(-0.5, 0.5);   /* a = b: a sphere */
slot[6] = chance(0.1) ? k_disabled_size[below(N_DISABLED)] : uniform(0.02, 0.2);
for (i = 7; i < 10; ++i) slot[i] = chance(0.5) ? 0.0 : uniform(-0.5, 0.5);   /* half of them at rest */
for (i = 10; i < 13; ++i) slot[i] = chance(0.5) ? 0.0 : uniform(-2.0, 2.0);"""
    c_disabled_slot = "slot[6] = k_disabled_size[below(N_DISABLED)];"
    contact_case = "through the goal link's sphere, or a pole of radius 1 at the base"
    c_contact_slot = """\
if (GOAL_LINK_SPHERE && chance(0.5)) {
    for (i = 0; i < 3; ++i) {
        const double half = uniform(-0.3, 0.3);
        slot[i] = at_q[i] - half;
        slot[3 + i] = at_q[i] + half;
    }
    slot[6] = uniform(1e-3, 0.3);
    must = 1;
} else {
    slot[0] = slot[3] = base[0];
    slot[1] = slot[4] = base[1];
    slot[5] = 1.0;
    slot[6] = 1.0;
}"""

    c_bound = """\
centre[0] = 0.5 * (slot[0] + slot[3]);
centre[1] = 0.5 * (slot[1] + slot[4]);
centre[2] = 0.5 * (slot[2] + slot[5]);
reach = 0.5 * sqrt((slot[3] - slot[0]) * (slot[3] - slot[0]) + (slot[4] - slot[1]) * (slot[4] - slot[1]) +
                   (slot[5] - slot[2]) * (slot[5] - slot[2])) + slot[6];"""

    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        return rows[:, 6] > 0

    def bound(self, slot):
        """The ball about the axis's midpoint: reach half the axis's length plus the radius."""
        e = [slot[3 + i] - slot[i] for i in range(3)]
        centre = [0.5 * (slot[i] + slot[3 + i]) for i in range(3)]
        return centre, 0.5 * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) ** 0.5 + slot[6]

    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        import casadi as ca

        a, e, r_c = slot[0:3], slot[3:6] - slot[0:3], slot[6]
        vel = slot[7:10]
        active = r_c > 0
        ee = ca.dot(e, e)
        has_axis = ee > 0
        t_raw = ca.if_else(has_axis, ca.dot(p - a, e) / ca.if_else(has_axis, ee, 1.0), 0.0)
        t = ca.fmin(ca.fmax(t_raw, 0.0), 1.0)
        d = p - (a + t * e)
        denom = ca.if_else(active, r_c + r, 1.0)
        dist = ca.fmax(ca.norm_2(d), EPS_DISTANCE)
        u = d / dist
        g = u / denom
        x_raw = dist / denom - 1
        dist_leaf = ca.fmax(dist, (1 + x_floor) * denom)
        x = dist_leaf / denom - 1
        v = pdot - vel
        inside = ca.logic_and(has_axis, ca.logic_and(t_raw > 0, t_raw < 1))
        e_hat = e / ca.sqrt(ca.if_else(has_axis, ee, 1.0))
        along = ca.if_else(inside, ca.dot(e_hat, v) ** 2, 0.0)
        curv = (ca.dot(v, v) - along - ca.dot(u, v) ** 2) / (denom * dist_leaf)
        return LeafMap(active, x_raw, x, g, ca.dot(g, v), curv, slot[10:13], static_share(vel))

    def segment_parameter(self, a, b, slot):
        """The robot segment's end of the closest pair of the two axes (:func:`.segment.segment_parameters`)."""
        return segment_parameters(a, b, slot[0:3], slot[3:6])[0]

    def smooth_distance(self, p, row):
        import casadi as ca

        a, e = row[0:3], row[3:6] - row[0:3]
        t = ca.fmin(ca.fmax(ca.dot(p - a, e) / (ca.dot(e, e) + 1e-12), 0.0), 1.0)
        return ca.sqrt(ca.sumsqr(p - a - t * e) + 1e-12) - row[6]

    def distance(self, p: np.ndarray, row) -> np.ndarray:
        a, b, r = np.asarray(row[0:3], dtype=float), np.asarray(row[3:6], dtype=float), float(row[6])
        if r <= 0:
            raise ValueError("capsule row has a radius <= 0 (a disabled slot): it has no distance")
        p = np.asarray(p, dtype=float)
        e = b - a
        ee = float(e @ e)
        t = np.zeros(p.shape[:-1]) if ee == 0 else np.clip((p - a) @ e / ee, 0.0, 1.0)
        return np.linalg.norm(p - a - t[..., None] * e, axis=-1) - r

    def position(self, row) -> np.ndarray:
        return 0.5 * (np.asarray(row[0:3], dtype=float) + np.asarray(row[3:6], dtype=float))

    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        return capsule_outline(np.asarray(row[0:3], dtype=float)[[i, j]], np.asarray(row[3:6], dtype=float)[[i, j]],
                               float(row[6]))

    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        """A capsule geom from ``a`` to ``b`` (a sphere where they coincide)."""
        import mujoco

        a, b, r = np.asarray(row[0:3], dtype=float), np.asarray(row[3:6], dtype=float), float(row[6])
        shift = self.position(row) if at_origin else np.zeros(3)
        if np.linalg.norm(b - a) == 0:
            return parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0],
                                   pos=list(a - shift), rgba=list(self.rgba), **attrs)
        return parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, 0, 0],
                               fromto=list(np.r_[a - shift, b - shift]), rgba=list(self.rgba), **attrs)

    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        """``{from: [ax, ay, az], to: [bx, by, bz], radius: r}``."""
        c = fields_of(entry, path, {"from", "to", "radius"}, {"from", "to", "radius"}, error)
        r = num(c["radius"], f"{path}.radius", error)
        if r <= 0:
            raise error(f"{path}.radius: must be > 0, got {r}")
        return vec(c["from"], f"{path}.from", error) + vec(c["to"], f"{path}.to", error) + (r,)

    def entry(self, row) -> dict[str, Any]:
        return {"from": [float(v) for v in row[0:3]], "to": [float(v) for v in row[3:6]], "radius": float(row[6])}

    marker_type = MARKER_CYLINDER

    def from_marker(self, position, rotation, scale) -> tuple[float, ...]:
        """A CYLINDER marker: the capsule along its z axis between the centres of its end faces, of the largest
        radius of its cross-section (it covers the cylinder, with a cap at each end)."""
        s, R = finite_scale(scale), np.asarray(rotation, dtype=float)
        half = 0.5 * s[2] * R[:, 2]
        c = np.asarray(position, dtype=float)
        return tuple(float(v) for v in c - half) + tuple(float(v) for v in c + half) + (0.5 * float(s[:2].max()),)

    def marker(self, row) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The cylinder between the ends (the caps are not drawn); a capsule with ``a = b`` has none."""
        a, b, r = np.asarray(row[0:3], dtype=float), np.asarray(row[3:6], dtype=float), float(row[6])
        length = float(np.linalg.norm(b - a))
        if length == 0:
            raise ValueError("a capsule of zero length has no CYLINDER marker (a SPHERE marker is its sphere)")
        return MARKER_CYLINDER, 0.5 * (a + b), rotation_to(b - a), np.array([2.0 * r, 2.0 * r, length])


KIND = Capsule()
