"""Sphere obstacles, optionally moving: ``x, y, z`` [m], radius [m], velocity ``vx, vy, vz`` [m/s], acceleration
``ax, ay, az`` [m/s^2] per slot (rows of 4 are spheres at rest); a radius <= 0 disables a slot.

**Map** (the relative differential map of dynamic fabrics, the reference's ``DynamicDifferentialMap``). For a
collision sphere of radius ``r`` at ``p`` and an obstacle of radius ``r_o`` at ``o(t)`` with velocity ``odot``
and acceleration ``oddot``, the leaf lives in the obstacle's frame, on ``d = p - o`` and ``v = pdot - odot``::

    x = |d| / (r_o + r) - 1,     g = u / (r_o + r),     u = d / |d|,     xdot = g . v
    c = s (|v|^2 - (u . v)^2) / ((r_o + r) |d|),      a_ref = oddot

with the obstacle's *static share* ``s = v0^2 / (v0^2 + |odot|^2)`` (``v0`` = :data:`MOVING_SPEED_SCALE`;
``s = 1`` exactly at rest): the relative map's curvature carries the obstacle's own tangential speed, and
with it the leaf asks a robot to follow a passing obstacle around (the README's conventions). The map returns
the curvature and ``s`` apart (``LeafMap.curvature_share``); the leaf takes their product, or with
``conventions: reference`` the curvature in full, as the reference does. Near contact
``|d|`` in the curvature is the centre distance at the floor, ``(1 + x_floor)(r_o + r)``. Self-collision uses
the same map against a sphere at rest (``moving=False``: a 4-value slot).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .kind import MARKER_SPHERE, LeafMap, WorldKind, circle, fields_of, finite_scale, num, vec
from .segment import point_parameter

#: speed scale v0 [m/s] of a moving obstacle's static share ``v0^2 / (v0^2 + |odot|^2)`` (module docstring)
MOVING_SPEED_SCALE = 0.02
#: the smallest centre distance the map divides by (coincident centres)
EPS_DISTANCE = 1e-9


def sphere_map(p, pdot, other, r, x_floor: float, moving: bool = True) -> LeafMap:
    """The map of the module docstring; ``other`` is ``[o; r_o; odot; oddot]`` or, ``moving=False``, ``[o; r_o]``."""
    import casadi as ca

    o, r_o = other[:3], other[3]
    v_rel = pdot - other[4:7] if moving else pdot
    active = r_o > 0
    denom = ca.if_else(active, r_o + r, 1.0)
    d = p - o
    dist = ca.fmax(ca.norm_2(d), EPS_DISTANCE)
    u = d / dist
    g = u / denom
    x_raw = dist / denom - 1
    # the centre distance the leaf is evaluated at: |d|, or the floor's (x = max(x_raw, x_floor))
    dist_leaf = ca.fmax(dist, (1 + x_floor) * denom)
    x = dist_leaf / denom - 1
    curv = (ca.dot(v_rel, v_rel) - ca.dot(u, v_rel) ** 2) / (denom * dist_leaf)
    if not moving:
        return LeafMap(active, x_raw, x, g, ca.dot(g, v_rel), curv)
    return LeafMap(active, x_raw, x, g, ca.dot(g, v_rel), curv, other[7:10], static_share(other[4:7]))


def static_share(velocity):
    """The curvature's static share ``v0^2 / (v0^2 + |odot|^2)`` of a frame moving with ``velocity``: 1 at rest
    (exactly), -> 0 for ``|odot| >> v0`` (module docstring)."""
    import casadi as ca

    return MOVING_SPEED_SCALE ** 2 / (MOVING_SPEED_SCALE ** 2 + ca.dot(velocity, velocity))


class Sphere(WorldKind):
    name, port, count, slot, order = "sphere", "obstacles", "n_obstacles", "obstacle", 0
    spec_field, limit = "max_obstacles", 10000
    stride, static_stride = 10, 4
    fields = ("x", "y", "z", "radius", "vx", "vy", "vz", "ax", "ay", "az")
    #: radius 0 disables a slot; the centre is far away so that no formula meets a zero distance
    unused = (0.0, 0.0, -1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    always_compiled = True
    symbol = "other"
    cpp_type = "Obstacle"
    cpp_doc = ("A sphere obstacle: centre [m], radius [m] (radius <= 0 disables the slot), and the centre's velocity "
               "[m/s] and acceleration [m/s^2]: {x, y, z, radius} is an obstacle at rest.")
    doc = ("sphere obstacles, per slot x, y, z [m], radius [m], vx, vy, vz [m/s], ax, ay, az [m/s^2]; "
           "radius <= 0 disables a slot")
    rgba = (0.9, 0.3, 0.2, 1.0)
    c_random_slot = """\
slot[0] = uniform(-0.8, 0.8);
slot[1] = uniform(-0.8, 0.8);
slot[2] = uniform(0.0, 1.2);
slot[3] = chance(0.1) ? k_disabled_size[below(N_DISABLED)] : uniform(0.03, 0.2);
for (i = 4; i < 7; ++i) slot[i] = chance(0.5) ? 0.0 : uniform(-0.5, 0.5);   /* half of them at rest */
for (i = 7; i < 10; ++i) slot[i] = chance(0.5) ? 0.0 : uniform(-2.0, 2.0);"""
    c_disabled_slot = "slot[3] = k_disabled_size[below(N_DISABLED)];"
    contact_case = "centred on the goal link's sphere, or of radius 1 at the base"
    c_contact_slot = """\
if (GOAL_LINK_SPHERE && chance(0.5)) {
    for (i = 0; i < 3; ++i) slot[i] = at_q[i];
    slot[3] = uniform(1e-3, 0.3);
    must = 1;
} else {
    slot[0] = base[0];
    slot[1] = base[1];
    slot[3] = 1.0;
}"""

    c_bound = """\
centre[0] = slot[0];
centre[1] = slot[1];
centre[2] = slot[2];
reach = slot[3];"""

    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        return rows[:, 3] > 0

    def bound(self, slot):
        """The sphere itself."""
        return slot[0:3], slot[3]

    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        return sphere_map(p, pdot, slot, r, x_floor)

    def segment_parameter(self, a, b, slot):
        """The axis point nearest to the centre (the nearest point to the surface too)."""
        return point_parameter(slot[:3], a, b)

    def smooth_distance(self, p, row):
        import casadi as ca

        return ca.sqrt(ca.sumsqr(p - row[0:3]) + 1e-12) - row[3]

    def distance(self, p: np.ndarray, row) -> np.ndarray:
        o, r = np.asarray(row[:3], dtype=float), float(row[3])
        return np.linalg.norm(np.asarray(p, dtype=float) - o, axis=-1) - r

    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        return [circle(np.asarray(row, dtype=float)[[i, j]], float(row[3]))]

    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        import mujoco

        pos = [0.0, 0.0, 0.0] if at_origin else [float(v) for v in row[:3]]
        return parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[float(row[3]), 0, 0], pos=pos,
                               rgba=list(self.rgba), **attrs)

    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        """``{position: [x, y, z], radius: r}`` (a ``motion``, read by the scenario, may stand beside them)."""
        o = fields_of(entry, path, {"position", "radius", "motion"}, {"position", "radius"}, error)
        r = num(o["radius"], f"{path}.radius", error)
        if r <= 0:
            raise error(f"{path}.radius: must be > 0, got {r}")
        return vec(o["position"], f"{path}.position", error) + (r,)

    def entry(self, row) -> dict[str, Any]:
        return {"position": [float(v) for v in row[:3]], "radius": float(row[3])}

    marker_type = MARKER_SPHERE

    def from_marker(self, position, rotation, scale) -> tuple[float, ...]:
        """A SPHERE marker: the sphere of its largest diameter about its centre (it covers an ellipsoid)."""
        return tuple(float(v) for v in position) + (0.5 * float(finite_scale(scale).max()),)

    def marker(self, row) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        return MARKER_SPHERE, np.asarray(row[:3], dtype=float), np.eye(3), np.full(3, 2.0 * float(row[3]))


KIND = Sphere()
